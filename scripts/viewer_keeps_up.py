"""Write docs/results/viewer-keeps-up*.md from the soak's own files (`python -m deixis_lab.viewer_soak --out DIR`
writes DIR/soak.json): one row per run, in the order given, so alternating runs of two viewer versions read as
the pairs they were measured in; with the machine's load beside every figure (it is shared) and, where the soak
measured it, the data rate the viewer's Rerun server received and sent the page.

Why a generator: the figures are the soak's, not copied by hand; the commit and the machine are written beside
them because a lag on a 2-core machine under other work is a property of that machine and moment, not of the
code alone.

    python scripts/viewer_keeps_up.py --commit COMMIT --note "..." current=out/keeps-up/current-1 \
        batched=out/keeps-up/batched-1 ... [--title "..."] [--out docs/results/viewer-keeps-up-live.md]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from deixis_lab.provenance import machine as _machine

STARTUP_S = 120.0  # the soak waits at most this long for deixis up's viewer before its clock starts


def _clean(r: dict[str, Any]) -> tuple[list[dict[str, Any]], int]:
    """The samples with impossible lags read as unread: a page cannot be further behind than the time since
    deixis up started (the run's clock plus the soak's start-up wait), so such a reading is a misdecoded stripe
    bit (one read 1629 s at 29 s), not a lag. Returns the samples and how many were misreads."""
    out, bad = [], 0
    for x in r["samples"]:
        if x["lag_s"] is not None and x["lag_s"] > x["t_s"] + STARTUP_S:
            x, bad = {**x, "lag_s": None}, bad + 1
        out.append(x)
    return out, bad


def _slope_mb_per_min(samples: list[dict[str, Any]], key: str) -> float | None:
    """Least-squares growth of `key` over the run's second half (the first minute is the page filling up)."""
    late = samples[len(samples) // 2 :]
    if len(late) < 3:
        return None
    t = np.array([s["t_s"] for s in late], float)
    y = np.array([s[key] for s in late], float)
    return float(np.polyfit(t, y, 1)[0] * 60)


def _fmt(v: float | None, digits: int = 1) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def _kb(r: dict[str, Any], key: str) -> str:
    """A data rate's median over the run's second half, kB/s; – where the soak did not measure it."""
    v = r.get(key)
    return "–" if v is None else f"{v:.0f}"


def row(label: str, r: dict[str, Any]) -> str:
    s, bad = _clean(r)
    stalled = sum(1 for x in s if x.get("stalled"))
    lags = [x["lag_s"] for x in s if x["lag_s"] is not None]
    last_min = [x["lag_s"] for x in s if x["lag_s"] is not None and x["t_s"] >= s[-1]["t_s"] - 60]
    b, v = r["browser_mb"], r["viewer_mb"]
    read = (f"{len(lags)}/{len(s)}" + (f" ({bad} misread)" if bad else "")
            + (f" (the last a stalled screenshot at {s[-1]['t_s']:.0f} s)" if stalled else ""))
    return (f"| {label} | {r['window'][0]}x{r['window'][1]} | {r['seconds']:.0f} | {r['load1'][0]}/{r['load1'][1]}"
            f"/{r['load1'][2]} | {_fmt(float(np.median(lags)) if lags else None)} | {_fmt(max(lags) if lags else None)}"
            f" | {_fmt(max(last_min) if last_min else None)} | {_fmt(lags[-1] if lags else None)} | {read}"
            f" | {b[0]}/{b[1]}/{b[2]} | "
            f"{_fmt(_slope_mb_per_min(s, 'browser_mb'), 0)} | {v[0]}/{v[1]}/{v[2]} | "
            f"{_kb(r, 'server_in_kb_s_median')} | {_kb(r, 'server_out_kb_s_median')} |")


def lag_trace(label: str, r: dict[str, Any]) -> str:
    pts = ", ".join(f"{x['t_s']:.0f}: {'stalled' if x.get('stalled') else _fmt(x['lag_s'])} (load {x['load1']})"
                    for x in _clean(r)[0])
    return f"- **{label}** (t s: lag s): {pts}"


def _rate_lines(path: str | None) -> list[str]:
    """What the viewer logs per second of sim time in each mode, with no page (the soak's --data-rate)."""
    if not path:
        return []
    r = json.loads(Path(path).read_text())
    live, full = r["live_kb_per_sim_s"], r["full_kb_per_sim_s"]
    return [f"Data the viewer logs, no page attached (`python -m deixis_lab.viewer_soak --data-rate`: its handlers fed "
            f"30 s of a synthetic 30 fps stream into an in-memory recording, the encoded chunks the gRPC sink sends): "
            f"live {live:.0f} kB per second of sim time, full history {full:.0f} ({live / full:.0%}).", ""]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", metavar="LABEL=DIR", help="a soak's --out directory, named")
    p.add_argument("--commit", required=True, help="the commit measured (the new layout's)")
    p.add_argument("--note", default="", help="a paragraph above the table: what was compared, how")
    p.add_argument("--after", default="", help="a paragraph below the table: what it shows")
    p.add_argument("--out", default="docs/results/viewer-keeps-up.md")
    p.add_argument("--data-rate", metavar="FILE", default=None,
                   help="the JSON of `python -m deixis_lab.viewer_soak --data-rate` (kB per second of sim time logged)")
    p.add_argument("--title", default="The live page keeps up? Batched entities against the per-entity layout")
    a = p.parse_args(argv)
    runs: list[tuple[str, dict[str, Any]]] = []
    for spec in a.runs:
        label, _, d = spec.partition("=")
        f = Path(d) / "soak.json"
        if not f.exists():
            print(f"{f}: missing (the soak did not finish)", file=sys.stderr)
            return 2
        runs.append((label, json.loads(f.read_text())))
    lines = [
        f"# {a.title}",
        "",
        f"Generated by `scripts/viewer_keeps_up.py` from `python -m deixis_lab.viewer_soak` runs; commit {a.commit}; "
        f"machine: {_machine()}, headless Chromium with software GL.",
        "",
        a.note,
        "",
        "| run | window | s | load1 first/max/last | lag median s | lag max s | lag max, last 60 s | lag, last read | "
        "lag read | "
        "browser MB first/max/last | browser MB/min, 2nd half | viewer MB first/max/last | "
        "server in kB/s, median 2nd half | server out (to the page) kB/s, median 2nd half |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *(row(label, r) for label, r in runs),
        "",
        a.after,
        "",
        *_rate_lines(a.data_rate),
        "Every sample's lag (the page's newest camera image against the wall clock, from the clock stripe; – where "
        "the stripe was not readable or misread), with the 1-minute load average on 2 cores:",
        "",
        *(lag_trace(label, r) for label, r in runs),
        "",
    ]
    Path(a.out).write_text("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
