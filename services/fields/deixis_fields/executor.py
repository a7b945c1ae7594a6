"""Where many noisy trials run: in this process, or on Ray (a local Ray, or a cluster by address).

A sweep, a `simulate --trials N`, a calibration (and, later, a cueing design) is many independent chunks of
work: a few trials of one condition under one model. `Executor.map` runs a list of `Task`s, here or on Ray,
calls `progress(task.size)` as each one finishes, and returns their results in the tasks' order. With a
`stream` file every finished task is appended to it as one JSON line the moment it comes back, so a run that is
interrupted and started again with the same file reruns only what is missing (resume). The results do not
depend on where a task ran: trial k of a condition always draws its noise from `default_rng([seed, k])`
(common random numbers), whichever chunk, process or node runs it.

    from deixis_fields.executor import Executor, trial_tasks, merge_trials
    with Executor(ray="local", num_cpus=2) as ex:          # or Executor() (here), Executor(ray="10.0.0.1:6379")
        tasks = trial_tasks(setup, "congruent", trials=1000, chunk=250)
        out = ex.map(run_trials, tasks, stream=Path("run.jsonl"), header={"what": "simulate", ...})
        result = merge_trials(setup, "congruent", out)      # one BatchResult, as run_condition gives

A stream file is `{"run": header}` on its first line, then `{"key": task.key, "result": ...}` per finished
task; a file whose header is not this run's is refused (StreamMismatch), a torn last line (the run was killed
while writing it) is ignored. Task results must be JSON values (encode_trials/decode_trials for trial
arrays). A task's function must be importable on the Ray workers (a module-level function of an installed
package; they read the same venv here).
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .trial import BatchResult, TrialSetup, run_condition

log = logging.getLogger(__name__)

LOCAL = "local"  # Executor(ray=LOCAL): start a Ray of this machine's own
OBJECT_STORE_BYTES = 200 * 1024 * 1024  # a local Ray's object store: small, the results are small


class StreamMismatch(ValueError):
    """The stream file holds another run's results (another header)."""


class RayUnreachable(RuntimeError):
    """No Ray cluster answered at the address given."""


@dataclass(frozen=True)
class Task:
    """One chunk of work: `fn(*args)` for the executor's function; `key` names it in a stream file (unique in
    a run, the same for the same work in a rerun); `size` is what it adds to the progress (e.g. its trials)."""

    key: str
    args: tuple
    size: int = 1


class Executor:
    """Runs tasks here (`ray=None`) or on Ray: `ray=LOCAL` starts a local Ray (`num_cpus` workers, default
    all cores), any other string is a cluster's address (`HOST:PORT`, as `ray start --head` prints). A Ray this
    executor started or connected to is shut down by `close()` (or leaving the `with` block)."""

    def __init__(self, ray: str | None = None, num_cpus: int | None = None,
                 object_store_bytes: int = OBJECT_STORE_BYTES) -> None:
        self.ray_address = ray
        self._ray: Any = None
        self.placed: dict[str, int] = {}  # tasks finished per node (its IP), on Ray; "here" otherwise
        if ray is not None:
            import ray as ray_module

            if ray_module.is_initialized():
                raise RuntimeError("Ray is already initialized in this process; close that executor first")
            if ray == LOCAL:
                ray_module.init(num_cpus=num_cpus, object_store_memory=object_store_bytes,
                                include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
            else:
                _reachable(ray)
                try:
                    ray_module.init(address=ray, log_to_driver=False, logging_level=logging.WARNING)
                except (ConnectionError, TimeoutError, RuntimeError, ValueError) as exc:
                    ray_module.shutdown()
                    raise RayUnreachable(f"no Ray cluster at {ray}: {str(exc).splitlines()[0]}") from exc
            self._ray = ray_module
            log.info("ray: %s, %s CPUs on %d node(s)", ray, ray_module.cluster_resources().get("CPU"),
                     len([n for n in ray_module.nodes() if n.get("Alive")]))

    @property
    def where(self) -> str:
        """Here (in this process), or the Ray it runs on: 'here', 'ray local' or 'ray HOST:PORT'."""
        return "here" if self._ray is None else f"ray {self.ray_address}"

    def cpus(self) -> int:
        """How many tasks can run at once: the cluster's CPUs, or 1 here."""
        if self._ray is None:
            return 1
        return int(self._ray.cluster_resources().get("CPU", 1))

    def nodes(self) -> int:
        """Nodes alive in the cluster (1 here)."""
        if self._ray is None:
            return 1
        return len([n for n in self._ray.nodes() if n.get("Alive")])

    def map(self, fn: Callable[..., Any], tasks: Sequence[Task], stream: Path | None = None,
            header: dict[str, Any] | None = None, progress: Callable[[int], Any] | None = None) -> list[Any]:
        """`fn(*task.args)` for every task; their results in the tasks' order. `stream`: append each result to
        this JSON-lines file as it finishes, and take the tasks already there from it (see the module doc);
        `header` is what makes two runs the same run (it must be a JSON value)."""
        keys = [t.key for t in tasks]
        if len(set(keys)) != len(keys):
            raise ValueError("task keys must be unique")
        done: dict[str, Any] = {}
        out: Any = None
        if stream is not None:
            done = read_stream(stream, header or {})
            if done:
                log.info("%s: %d of %d tasks already done", stream, len(done.keys() & set(keys)), len(tasks))
            out = stream.open("a")
            if stream.stat().st_size == 0:
                _write(out, {"run": header or {}})
        try:
            results: dict[str, Any] = {}
            for t in tasks:
                if t.key in done:
                    results[t.key] = done[t.key]
                    if progress is not None:
                        progress(t.size)
            todo = [t for t in tasks if t.key not in results]
            for task, value in self._run(fn, todo):
                results[task.key] = value
                if out is not None:
                    _write(out, {"key": task.key, "result": value})
                if progress is not None:
                    progress(task.size)
            return [results[k] for k in keys]
        finally:
            if out is not None:
                out.close()

    def _run(self, fn: Callable[..., Any], tasks: list[Task]) -> Iterator[tuple[Task, Any]]:
        if self._ray is None:
            for t in tasks:
                value = fn(*t.args)
                self.placed["here"] = self.placed.get("here", 0) + 1
                yield t, value
            return
        ray = self._ray
        remote = ray.remote(num_cpus=1)(_on_node)
        shared: dict[int, Any] = {}  # one object-store copy of each argument object the tasks share (a setup)

        def put(a: Any) -> Any:
            if isinstance(a, (int, float, str, bool)) or a is None:
                return a
            if id(a) not in shared:
                shared[id(a)] = ray.put(a)
            return shared[id(a)]

        pending = {remote.remote(fn, *[put(a) for a in t.args]): t for t in tasks}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    node, value = ray.get(ref)
                    self.placed[node] = self.placed.get(node, 0) + 1
                    yield pending.pop(ref), value
        finally:
            for ref in pending:  # an interrupted map leaves no work behind on the cluster
                ray.cancel(ref, force=True)

    def describe(self) -> dict[str, Any]:
        """Where the work ran, for a result file: where, nodes, CPUs, and tasks finished per node."""
        return {"where": self.where, "nodes": self.nodes(), "cpus": self.cpus(), "tasks_by_node": dict(self.placed)}

    def close(self) -> None:
        if self._ray is not None:
            self._ray.shutdown()
            self._ray = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _reachable(address: str, timeout_s: float = 5.0) -> None:
    """RayUnreachable unless something listens at HOST:PORT (ray.init itself would retry for minutes)."""
    import socket

    host, _, port = address.rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout_s).close()
    except (OSError, ValueError) as exc:
        raise RayUnreachable(f"no Ray cluster at {address} (expected HOST:PORT of `ray start --head`): "
                             f"{exc}") from exc


def _on_node(fn: Callable[..., Any], *args: Any) -> tuple[str, Any]:
    """A Ray task: fn(*args) and the IP of the node that ran it."""
    import ray

    return ray.util.get_node_ip_address(), fn(*args)


def read_stream(path: Path, header: dict[str, Any]) -> dict[str, Any]:
    """The finished tasks of a stream file (key -> result), {} for a missing or empty file; StreamMismatch when
    its header is not `header`. A torn last line is dropped from the file, so appends start on a clean line."""
    if not path.exists() or path.stat().st_size == 0:
        return {}
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    good = len(raw) if raw.endswith(b"\n") else len(raw) - len(lines[-1])
    try:
        first = json.loads(lines[0])
    except json.JSONDecodeError:
        first = None
    if not isinstance(first, dict) or "run" not in first:
        raise StreamMismatch(f"{path}: not a stream file (its first line is not a run header)")
    if first["run"] != json.loads(json.dumps(header)):
        raise StreamMismatch(f"{path}: holds another run's results (header {first['run']!r}); "
                             f"name a new file or delete it")
    done = {}
    for line in lines[1:]:
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            break  # only the last line can be torn (what follows it was not written)
        done[entry["key"]] = entry["result"]
    if good < len(raw):
        with path.open("r+b") as f:
            f.truncate(good)
        log.warning("%s: dropped a torn last line", path)
    return done


def _write(f: Any, entry: dict[str, Any]) -> None:
    f.write(json.dumps(entry, allow_nan=False) + "\n")
    f.flush()
    os.fsync(f.fileno())


# -- trials of a condition in chunks: what sweep, simulate and calibration map ----------------------------------

FIELDS = ("onset", "offset", "amplitude", "landing")


def trial_tasks(setup: TrialSetup, name: str, trials: int, chunk: int, key: str = "",
                t_max: int | None = None) -> list[Task]:
    """Trials 0..trials-1 of condition `name` as chunks of at most `chunk` trials, for `run_trials`."""
    if chunk < 1:
        raise ValueError("chunk must be >= 1")
    prefix = key or name
    return [Task(f"{prefix}|{lo}", (setup, name, lo, min(chunk, trials - lo), t_max), min(chunk, trials - lo))
            for lo in range(0, trials, chunk)]


def run_trials(setup: TrialSetup, name: str, first: int, count: int, t_max: int | None = None) -> dict[str, Any]:
    """Trials first..first+count-1 of condition `name` (a Task's function): encode_trials of their outcome."""
    return encode_trials(run_condition(setup, name, count, t_max=t_max, first=first))


def encode_trials(res: BatchResult) -> dict[str, Any]:
    """A batch's per-trial outcome as JSON values (NaN as null), exactly: floats round-trip through JSON."""
    def values(a: np.ndarray) -> list:
        return [None if isinstance(v, float) and not math.isfinite(v) else v for v in a.tolist()]

    return {"t_max": res.t_max, **{k: values(getattr(res, k)) for k in FIELDS}}


def decode_trials(chunks: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Chunks of encode_trials, in trial order, as one array per field."""
    out: dict[str, np.ndarray] = {}
    for k in FIELDS:
        vals = [v for c in chunks for v in c[k]]
        if k in ("onset", "offset"):
            out[k] = np.array(vals, dtype=int)
        else:
            out[k] = np.array([math.nan if v is None else v for v in vals], dtype=float)
    return out


def merge_trials(setup: TrialSetup, name: str, chunks: Sequence[dict[str, Any]]) -> BatchResult:
    """One condition's chunks (in trial order) as the BatchResult run_condition would give."""
    a = decode_trials(chunks)
    t_max = chunks[0]["t_max"] if chunks else setup.protocols.condition(name).t_max
    return BatchResult(setup.model.name, name, setup.seed, a["onset"], a["offset"], a["amplitude"], a["landing"],
                       t_max, setup.noise_method)


def run_condition_on(executor: Executor, setup: TrialSetup, name: str, trials: int, chunk: int | None = None,
                     stream: Path | None = None, header: dict[str, Any] | None = None,
                     progress: Callable[[int], Any] | None = None) -> BatchResult:
    """run_condition on an executor: the same trials in chunks (default chunk: the setup's batch)."""
    tasks = trial_tasks(setup, name, trials, chunk or setup.batch)
    return merge_trials(setup, name, executor.map(run_trials, tasks, stream, header, progress))


def run_header(setup: TrialSetup, **what: Any) -> dict[str, Any]:
    """What makes two runs of trials the same run in a stream file: the model's parameters, the protocol file's
    conditions, the seed, the noise method, dtype and device, and what the caller adds (trials, a grid...)."""
    return json.loads(json.dumps({
        "model": setup.model.name, "params": setup.model.params(), "protocols": digest(setup.protocols.data),
        "seed": setup.seed, "noise_method": setup.noise_method, "dtype": np.dtype(setup.dtype).name,
        "device": setup.device, "dt": setup.dt, "first_saccade": setup.first_saccade, **what}, default=str))


def digest(data: Any) -> str:
    """A short, stable name of a JSON value (its sorted dump's SHA-256, 16 hex digits): a stream key or header
    entry for what a task ran on (a protocol file's conditions, a candidate's parameters)."""
    import hashlib

    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]
