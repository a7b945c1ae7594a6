"""A system under test and a plain bus client that watches it from outside, for the fault drills.

Why on its own: a fault drill must judge the system as any other client would, from the wire contract alone
(proto/README.md), so this module imports nothing of deixis: plain `zenoh`, `msgpack` and /proc. `System` runs
`deixis up` on a free loopback port in its own process group and finds its children in /proc; `Probe` is a
Zenoh client of that router that sees liveliness, info replies (pid, counters) and the pipeline's outputs.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import msgpack
import zenoh

PREFIX = "deixis"
OUTPUTS = ("camera/left", "objects", "features/edges", "pointing")
WATCHED = (*OUTPUTS, "fields/activation")  # whose arrival times the probe keeps (fields answers on activation)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def poll(pred: Callable[[], Any], timeout_s: float, interval_s: float = 0.05) -> Any:
    """`pred()` once it is truthy, or None after `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = pred()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval_s)


def rss_kb(pid: int) -> int:
    """Resident set size of `pid` in kB, 0 if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def tree_rss_kb(pid: int) -> int:
    """Resident set size of `pid` and of every process below it, in kB: a service's own children (the viewer's
    Rerun server, which holds its buffer for late viewers) are its memory too."""
    parents: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parents.setdefault(int(f.read().rsplit(")", 1)[1].split()[1]), []).append(int(entry))
            except (OSError, IndexError, ValueError):
                continue
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss_kb(p)
        todo += parents.get(p, [])
    return total


def cpu_ticks(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except (OSError, IndexError, ValueError):
        return -1


def spares_idle(pids: list[int], window_s: float = 0.5) -> bool:
    """Whether none of `pids` used CPU over `window_s` (a spare blocked on its pipe uses none)."""
    before = [cpu_ticks(p) for p in pids]
    threading.Event().wait(window_s)
    return before == [cpu_ticks(p) for p in pids]


class System:
    """`deixis up` on a free loopback port; its children by name; a clean stop, timed."""

    def __init__(self, services: tuple[str, ...] = (), extra: tuple[str, ...] = ()) -> None:
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        argv = [sys.executable, "-m", "deixis_runtime.cli", "up", "--listen", self.endpoint]
        if services:
            argv += ["--services", ",".join(services)]
        argv += list(extra)
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines: list[str] = []
        self.probe: Probe | None = None
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def children(self) -> dict[str, int]:
        """{'router': pid, 'perception': pid, ...}: the router from /proc (a child of `deixis up`), each service
        from its own info reply once a probe is attached (a warm spare promoted to the service keeps its
        `--standby` command line, so /proc cannot tell it from a spare)."""
        out = {n: p for n, p in self._proc_children().items() if n == "router" or self.probe is None}
        if self.probe is not None:
            out.update({n: i["pid"] for n, i in self.probe.infos().items() if i.get("pid")})
        return out

    def spares(self) -> list[int]:
        """The pids of the children waiting as warm spares (not promoted: no info reply names them)."""
        live = set(self.children().values())
        return [p for n, p in self._proc_children(spares=True).items() if n.startswith("spare:") and p not in live]

    def _proc_children(self, spares: bool = False) -> dict[str, int]:
        out: dict[str, int] = {}
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                if ppid != self.proc.pid:
                    continue
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    argv = f.read().decode(errors="replace").split("\0")
            except (OSError, IndexError, ValueError):
                continue
            if "router" in argv:
                out["router"] = int(entry)
            elif "service" in argv:
                name = argv[argv.index("service") + 1]
                if "--standby" in argv:
                    if spares:
                        out[f"spare:{name}:{entry}"] = int(entry)
                    elif name not in out:
                        out[name] = int(entry)
                else:
                    out[name] = int(entry)
        return out

    def stop(self, timeout_s: float = 15.0) -> dict[str, Any]:
        """SIGINT `deixis up` as Ctrl-C would; how long it took, its status, and which children it SIGKILLed."""
        mark = len(self.lines)
        t0 = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            rc = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            rc = self.proc.wait()
        took = time.monotonic() - t0
        self._reader.join(2.0)
        killed = [ln for ln in self.lines[mark:] if "killing it" in ln]
        return {"shutdown_s": round(took, 3), "rc": rc, "sigkilled": killed}

    def log_count(self, text: str) -> int:
        return sum(text in ln for ln in self.lines)


class Probe:
    """A Zenoh client of the system's router: liveliness, info replies, output arrival times, raw puts."""

    def __init__(self, endpoint: str, timeout_s: float = 60.0) -> None:
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"client"')
        cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("connect/retry", '{"period_init_ms": 100, "period_max_ms": 500}')
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.session = zenoh.open(cfg)
                break
            except zenoh.ZError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.last: dict[str, float] = {}
        self.samples: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._subs = [self.session.declare_subscriber(f"{PREFIX}/{k}", self._on_sample) for k in WATCHED]
        self._subs.append(self.session.declare_subscriber(f"{PREFIX}/**", self._keep_one))

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.last[str(sample.key_expr)] = time.monotonic()

    def _keep_one(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key not in self.samples and not key.endswith("camera/left"):
            self.samples[key] = sample.payload.to_bytes()

    def alive(self) -> set[str]:
        """The names of the liveliness tokens under `deixis/alive/` now."""
        return self._tokens("alive")

    def ready(self) -> set[str]:
        """The names of the liveliness tokens under `deixis/ready/` now: the services that say they answer."""
        return self._tokens("ready")

    def _tokens(self, kind: str) -> set[str]:
        names = set()
        with contextlib.suppress(zenoh.ZError):
            for r in self.session.liveliness().get(f"{PREFIX}/{kind}/**", timeout=1.0):
                if r.ok is not None:
                    names.add(str(r.ok.key_expr).rsplit("/", 1)[1])
        return names

    def infos(self) -> dict[str, dict[str, Any]]:
        """Each service's info reply (name, pid, counters), by name."""
        out = {}
        with contextlib.suppress(zenoh.ZError):
            for r in self.session.get(f"{PREFIX}/info/*", payload=msgpack.packb({}), timeout=2.0):
                if r.ok is not None:
                    info = msgpack.unpackb(r.ok.payload.to_bytes())
                    out[info.get("name", str(r.ok.key_expr))] = info
        return out

    def fresh_since(self, t0: float, keys: tuple[str, ...] = OUTPUTS) -> bool:
        """Whether every one of `keys` delivered a sample after `t0` (monotonic)."""
        with self._lock:
            return all(self.last.get(f"{PREFIX}/{k}", -1.0) > t0 for k in keys)

    def put(self, key: str, payload: bytes) -> None:
        self.session.put(f"{PREFIX}/{key}", payload)

    def get(self, key: str, request: dict[str, Any], timeout_s: float = 2.0) -> list[Any]:
        """Replies of a query as decoded maps; an error reply as {'error': text}."""
        out: list[Any] = []
        for r in self.session.get(f"{PREFIX}/{key}", payload=msgpack.packb(request), timeout=timeout_s):
            if r.ok is not None:
                out.append(msgpack.unpackb(r.ok.payload.to_bytes()))
            elif r.err is not None:
                try:
                    out.append(msgpack.unpackb(r.err.payload.to_bytes()))
                except Exception:
                    out.append({"error": r.err.payload.to_string()})
        return out

    def close(self) -> None:
        for s in self._subs:
            with contextlib.suppress(Exception):
                s.undeclare()
        self.session.close()


@contextlib.contextmanager
def running(services: tuple[str, ...] = (), ready_s: float = 120.0, extra: tuple[str, ...] = ()
            ) -> Iterator[tuple[System, Probe]]:
    """A system with every service ready (its ready token out), and a probe on it; stopped on exit. `extra`:
    more `deixis up` flags."""
    system = System(services, extra)
    probe = None
    try:
        probe = Probe(system.endpoint, ready_s)
        system.probe = probe
        want = set(services) or {"robot_sim", "perception", "features", "gesture_nets", "fields", "viewer"}
        names = poll(lambda: want <= probe.ready(), ready_s, 0.3)
        if not names:
            raise TimeoutError(f"services not ready within {ready_s:g} s: alive {sorted(probe.alive())}, "
                               f"ready {sorted(probe.ready())}")
        if "--no-standby" not in extra:  # every warm spare made and done with its imports (idle on its pipe)
            poll(lambda: len(system.spares()) >= len(want) and spares_idle(system.spares()), ready_s, 0.5)
        yield system, probe
    finally:
        if probe is not None:
            probe.close()
        if system.proc.poll() is None:
            system.stop()


@contextlib.contextmanager
def cpu_hogs(n: int, seconds: float) -> Iterator[None]:
    """`n` busy processes, each ending by itself after `seconds` (bounded even if this process dies)."""
    code = f"import time\nend = time.time() + {seconds}\nwhile time.time() < end: pass\n"
    hogs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(n)]
    try:
        yield
    finally:
        for h in hogs:
            h.terminate()
        for h in hogs:
            h.wait()
