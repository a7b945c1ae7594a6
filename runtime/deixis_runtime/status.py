"""`deixis status`: the live services, from their liveliness tokens, with what each says of itself.

Each service holds two tokens: `alive` (it holds a session) and `ready` (it answers: its setup and warm-up are
done). After a restart they can be seconds apart (fields compiles its engine, gesture_nets loads its networks),
so both are shown, and a healthcheck asks for both.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from deixis_proto import alive_key, info_key, ready_key

from .bus import Bus
from .config import BusConfig


def _token_names(bus: Bus, prefix: str, timeout_s: float) -> set[str]:
    """The service names of the liveliness tokens under `prefix` (a key ending in '/')."""
    names = set()
    for reply in bus.session.liveliness().get(f"{prefix}**", timeout=timeout_s):
        if reply.ok is not None:
            names.add(str(reply.ok.key_expr)[len(prefix) :])
    return names


def _has_token(bus: Bus, key: str, timeout_s: float) -> bool:
    return any(r.ok is not None for r in bus.session.liveliness().get(key, timeout=timeout_s))


def live_services(bus: Bus, timeout_s: float = 1.0) -> list[dict[str, Any]]:
    """One row per liveliness token under `<prefix>/alive/`, joined with the service's info queryable and with
    whether it holds its ready token (`ready`)."""
    names = _token_names(bus, alive_key("", bus.prefix), timeout_s)
    ready = _token_names(bus, ready_key("", bus.prefix), timeout_s)
    rows = []
    for name in sorted(names):
        info = bus.query(info_key(name, bus.prefix), timeout_s=timeout_s)
        row: dict[str, Any] = {"name": name, "host": "?", "pid": None, "since": None}
        if info and "error" not in info[0]:
            row.update(info[0])
        row["alive"] = True
        row["ready"] = name in ready  # the token, not the info's word: what a healthcheck reads too
        rows.append(row)
    return rows


def format_rows(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "no live services"
    lines = [f"{'service':<14} {'host':<16} {'pid':>7}  {'since':<19}  {'alive':<5}  {'ready':<5}  in/out/rejected"]
    for r in rows:
        since = dt.datetime.fromtimestamp(r["since"]).strftime("%Y-%m-%d %H:%M:%S") if r.get("since") else "?"
        c = r.get("counters") or {}
        tot = [sum(v.get(k, 0) for v in c.values()) for k in ("in", "out", "rejected")]
        alive = "yes" if r.get("alive", True) else "no"
        ready = "yes" if r.get("ready") else "no"
        lines.append(
            f"{r['name']:<14} {r.get('host', '?'):<16} {r.get('pid') or '?':>7}  {since:<19}  {alive:<5}  "
            f"{ready:<5}  {tot[0]}/{tot[1]}/{tot[2]}"
        )
    return "\n".join(lines)


def status(cfg: BusConfig) -> list[dict[str, Any]]:
    with Bus.open(cfg, "status") as bus:
        return live_services(bus)


def check(cfg: BusConfig, name: str, timeout_s: float) -> str | None:
    """None when `name` is healthy: its liveliness and ready tokens are on the router and its info queryable
    answers; else the one line saying which is missing. What a container's healthcheck runs (`deixis status
    --check`).

    Why all three: a token says the process holds a session; the ready token that it has warmed up and answers
    (a restarted fields holds its alive token seconds before its first step); an answer that its event loop still
    runs (a hung service keeps its tokens).
    """
    with Bus.open(cfg, "status") as bus:
        alive, ready = alive_key(name, bus.prefix), ready_key(name, bus.prefix)
        if not _has_token(bus, alive, timeout_s):
            return f"{name}: no liveliness token on {alive}"
        if not _has_token(bus, ready, timeout_s):
            return f"{name}: live, but not ready yet (no token on {ready})"
        info = bus.query(info_key(name, bus.prefix), timeout_s=timeout_s)
        if not info or "error" in info[0]:
            return f"{name}: live, but its info queryable did not answer within {timeout_s:g} s"
    return None
