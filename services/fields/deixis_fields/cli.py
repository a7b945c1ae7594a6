"""`deixis fields ...`: simulate a protocol over many trials (or replay recorded inputs) and the live params; the
lab adds its studies (`sweep`, `infer`: lab/deixis_lab/fields/cli.py; `cueing`: lab/deixis_lab/cueing/cli.py)
where it is installed.

    deixis fields simulate --model iowa --age 7 --protocol none --trials 200
    deixis fields simulate --model paper --protocol incongruent --trials 300 --seed 1 --json
    deixis fields simulate --model paper --protocol congruent --plot fig2.png
    deixis fields simulate --model retina --protocol below --plot below.png --plot-steps 200,onset,offset
    deixis fields simulate --model paper --protocol object --trials 10000 --batch 10000 --device cuda
    deixis fields simulate --model paper --inputs recorded.json --seed 3
    deixis fields simulate --protocol object --trials 2000 --ray 10.0.0.1:6379  # on the cluster `ray start` made
    deixis fields cueing --age 7 --trials 100 --seed 0 --plot cueing.png
    deixis fields cueing --model cueing --age 7 --trials 32 --json   # the memory-trace model
    deixis fields cueing --age 5 --hand stays --gate-edge-ms 100   # opt-in: the edge only while the hand moves + T ms
    deixis fields cueing --age 5 --trace-ms 600   # opt-in: a memory where edge and flow coincided, held T ms past it
    deixis fields params get            # the running service's parameters, over the bus
    deixis fields params set c_pa 5.5
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from .spec import ModelSpec, ProtocolSpec, SpecError

T = TypeVar("T")


def _model(args: argparse.Namespace) -> tuple[ModelSpec, ProtocolSpec]:
    model = ModelSpec.load(args.model, variant=args.age)
    for item in args.set or []:
        name, _, value = item.partition("=")
        try:
            model.set_param(name, float(value))
        except ValueError as exc:
            raise SpecError(f"--set {item!r}: {exc}") from exc
    protocols = ProtocolSpec.load(args.protocol_file or model.source.replace(".toml", ".protocol.toml")
                                  if model.source.endswith(".toml") else args.protocol_file or args.model)
    if getattr(args, "gate_edge_ms", None) is not None:
        from .cue_inputs import gate_edge_by_flow

        protocols = gate_edge_by_flow(protocols, args.gate_edge_ms)
    if getattr(args, "trace_ms", None) is not None:  # after the gate: it finds the coincidences either way
        from .cue_inputs import coincidence_trace

        protocols = coincidence_trace(protocols, args.trace_ms)
    return model, protocols


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    return value


def cmd_simulate(args: argparse.Namespace) -> int:
    from .summary import format_text, summarize
    from .trial import TrialSetup, run_condition

    try:
        model, protocols = _model(args)
        if args.inputs:
            return _replay(args, model, protocols)
        if not args.protocol:
            raise SpecError(f"--protocol is required (one of: {', '.join(protocols.names)})")
        cond = protocols.condition(args.protocol)
        _check_run(args)
        from .figure import parse_plot_steps

        try:  # before the trials: a bad --plot-steps must not cost the run
            at = parse_plot_steps(args.plot_steps)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
    except SpecError as exc:
        sys.stderr.write(f"deixis fields simulate: {exc}\n")
        return 2
    from tqdm import tqdm

    with tqdm(total=args.trials, unit="trial", file=sys.stderr, disable=args.no_progress or None) as bar:
        setup = TrialSetup(model, protocols, args.seed, batch=args.batch, device=args.device)
        ran: dict[str, Any] | None = None  # where the executor ran the trials (--ray, --stream)
        if args.ray is None and args.stream is None:
            result = run_condition(setup, args.protocol, args.trials, bar.update)
        else:
            from .executor import run_condition_on, run_header

            header = run_header(setup, what="simulate", protocol=args.protocol, trials=args.trials,
                                chunk=args.chunk or args.batch)
            done = on_executor("simulate", args, lambda ex: run_condition_on(
                ex, setup, args.protocol, args.trials, args.chunk, args.stream, header, bar.update))
            if isinstance(done, int):
                return done
            result, ran = done
    summary = summarize(result, cond.scoring)
    if ran is not None:
        summary["executor"] = ran
    if args.plot:
        summary["plot"] = str(args.plot)
    unit = str(model.data.get("space", {}).get("unit", ""))
    print(json.dumps(_clean(summary)) if args.json else format_text(summary, unit), flush=True)
    if args.plot and model.data.get("space", {}).get("samples_y"):  # a 2-D model: its fields as images
        from .figure import plot_retina, record_retina_trial

        def draw_2d() -> object:
            hist = record_retina_trial(model, protocols, args.protocol, args.seed, 0, at)
            where = (f"first saccade at step {hist.onset} to ({hist.target[0]:.1f}, {hist.target[1]:.1f}) {unit}"
                     if hist.onset > 0 else "no saccade")
            return plot_retina(hist, args.plot, f"{model.name} / {args.protocol}, seed {args.seed}, trial 0: "
                                                f"{where}")

        return _write_plot("simulate", args.plot, draw_2d)
    if args.plot:
        from .figure import plot_history, record_trial

        def draw() -> object:
            hist = record_trial(model, protocols, args.protocol, args.seed, 0)
            hist.space_label = f"field space ({unit})" if unit else "field space (samples' coordinate)"
            return plot_history(hist, args.plot, f"{model.name} / {args.protocol}, seed {args.seed}, trial 0: "
                                                 f"onset {hist.onset} steps (ms)")

        return _write_plot("simulate", args.plot, draw)
    return 0


def _write_plot(command: str, path: str, draw: Callable[[], object]) -> int:
    """Draw a figure after the figures it shows were printed: a file that cannot be written is then one line
    (and exit 1), not a traceback that hides the statistics the run computed."""
    try:
        draw()
    except (OSError, ValueError) as exc:  # ValueError: matplotlib's unknown file format
        why = getattr(exc, "strerror", None) or str(exc).splitlines()[0]
        sys.stderr.write(f"deixis fields {command}: --plot {path}: cannot write the figure: {why} "
                         f"(the figures above stand)\n")
        return 1
    return 0


def _executor(args: argparse.Namespace) -> Any:
    """The executor.py Executor that --ray names (none: here)."""
    from .executor import Executor

    return Executor(args.ray, num_cpus=args.ray_cpus)


def on_executor(command: str, args: argparse.Namespace, work: Callable[[Any], T],
                prog: str | None = None) -> tuple[T, dict] | int:
    """work(executor) on the executor --ray names: (its result, where it ran), or, for the executor's two
    errors, one line on stderr and the exit code (2: --stream holds another run's results; 3: no Ray cluster
    answered). `deixis fields simulate`, the lab's `sweep` and `cueing`, and the cueing fit (`prog`: the name its
    lines start with, default `deixis fields COMMAND`) run their trials through it."""
    from .executor import RayUnreachable, StreamMismatch

    prog = prog or f"deixis fields {command}"

    try:
        with _executor(args) as ex:
            return work(ex), ex.describe()
    except StreamMismatch as exc:
        sys.stderr.write(f"{prog}: --stream {exc}\n")
        return 2
    except RayUnreachable as exc:
        sys.stderr.write(f"{prog}: --ray {exc}\n")
        return 3


def _executor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="run the trials on Ray in chunks (executor.py): a local Ray without ADDRESS, else the "
                        "cluster at ADDRESS (HOST:PORT of `ray start --head`); the same trials as without")
    p.add_argument("--ray-cpus", type=int, default=None, metavar="N", help="a local Ray's CPUs (default: all)")
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="trials a Ray task (or a streamed chunk) runs (default: --batch)")
    p.add_argument("--stream", type=Path, default=None, metavar="FILE",
                   help="append each finished chunk to FILE (JSON lines); a rerun with the same FILE and the same "
                        "settings resumes: only the chunks missing from it run")


def _check_run(args: argparse.Namespace) -> None:
    """The settings every batch run shares: a trial count and a device that can run."""
    if args.trials < 1:
        raise SpecError("--trials must be >= 1")
    if getattr(args, "chunk", None) is not None and args.chunk < 1:
        raise SpecError("--chunk must be >= 1")
    if args.device != "numpy":
        from .simulator.backends.torch_backend import torch_device

        try:
            torch_device(args.device, args.torch_threads)
        except ValueError as exc:
            raise SpecError(f"--device: {exc}") from exc


def _replay(args: argparse.Namespace, model: ModelSpec, protocols: ProtocolSpec) -> int:
    from .noise import default_noise_method
    from .service.record import replay

    events, last, data = replay(args.inputs, model, protocols, seed=args.seed if args.seed_given else None)
    first = events[0] if events else None
    out = {"inputs": args.inputs, "model": model.name, "seed": args.seed if args.seed_given else data["seed"],
           "noise_method": default_noise_method(model), "trial": data["trial"], "steps": last,
           "onset_step": first.onset if first else None,
           "landing": first.landing if first else None,
           "events": [{"onset": e.onset, "offset": e.offset, "amplitude": e.amplitude, "landing": e.landing}
                      for e in events]}
    if args.json:
        print(json.dumps(_clean(out)))
    else:
        print(f"replayed {args.inputs}: {last} steps, seed {out['seed']}, trial {out['trial']}: "
              f"first saccade onset {out['onset_step']}, landing {out['landing']}")
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    from deixis_proto import params_key
    from deixis_runtime.bus import Bus
    from deixis_runtime.config import BusConfig
    from deixis_runtime.params_service import params_request
    from deixis_runtime.session import BusUnreachable

    request = params_request()
    if args.params_command == "set":
        try:
            request = params_request({args.name: float(args.value)})
        except ValueError:
            sys.stderr.write(f"deixis fields params set: VALUE must be a number, got {args.value!r}\n")
            return 2
    try:
        cfg = BusConfig(connect=tuple(args.connect.split(",")), prefix=args.prefix,
                        connect_timeout_s=args.timeout_s)
        with Bus.open(cfg, "fields-cli") as bus:
            replies = bus.query(params_key("fields", args.prefix), request, timeout_s=args.timeout_s)
    except (BusUnreachable, ValueError) as exc:
        sys.stderr.write(f"deixis fields params: {exc}\n")
        return 3
    if not replies:
        sys.stderr.write("deixis fields params: no fields service answered (is it running?)\n")
        return 3
    reply = replies[0]
    print(json.dumps(reply, indent=2))
    return 1 if reply.get("error") else 0


def register(subparsers: Any) -> None:
    """Add `deixis fields simulate | params get | params set NAME VALUE`, then the lab's (sweep, infer, cueing)."""
    p = subparsers.add_parser("fields", help="the dynamic field model: simulate trials, sweep positions, "
                                             "live parameters")
    sub = p.add_subparsers(dest="fields_command", required=True)
    s = sub.add_parser("simulate", help="run a protocol over many noisy trials and print the distributions")
    s.add_argument("--protocol", default=None, metavar="NAME",
                   help=f"condition in the protocol file (required unless --inputs); the shipped models' own: "
                        f"{_shipped_protocols()}")
    _trial_args(s, trials=300)
    _executor_args(s)
    s.add_argument("--inputs", default=None, help="replay a recorded-inputs JSON file (the service's record)")
    s.add_argument("--plot", default=None,
                   help="draw trial 0 into this PNG: for a 1-D model (paper, iowa) the paper's Figure 2, each field "
                        "over space x time and the nodes; for a 2-D model (retina) each field as an image, azimuth "
                        "x elevation in degrees, at the --plot-steps times, with the inputs (an object's place, the "
                        "pointing rays), the fovea, the outline where the output passes 0.5 and the first "
                        "saccade's target, and the nodes over time")
    s.add_argument("--plot-steps", default=None, metavar="STEPS",
                   help="2-D models: the model steps --plot shows, comma-separated, with the words onset (the "
                        "fields the saccade's target was read from) and offset; default 100,300,onset,offset")
    s.set_defaults(func=_simulate_entry)
    pp = sub.add_parser("params", help="get or set the running fields service's parameters over the bus")
    psub = pp.add_subparsers(dest="params_command", required=True)
    pg = psub.add_parser("get", help="print every parameter and whether it may change live")
    ps = psub.add_parser("set", help="change one parameter live")
    ps.add_argument("name", help="the parameter, e.g. c_pa (`params get` lists them and which may change live)")
    ps.add_argument("value", help="its new value, a number")
    for q in (pg, ps):
        q.add_argument("--connect", default="tcp/127.0.0.1:7447", help="router endpoint (default tcp/127.0.0.1:7447)")
        q.add_argument("--prefix", default="deixis", help="key prefix of the running system (default deixis)")
        q.add_argument("--timeout-s", type=float, default=3.0,
                       help="how long to wait for the router and the service's answer (default 3)")
    pp.set_defaults(func=cmd_params)
    from deixis_runtime import registry  # the lab's studies: sweep, infer, cueing (lab/pyproject.toml), if installed

    registry.register_all(registry.FIELDS_COMMANDS, sub)


def _trial_args(p: argparse.ArgumentParser, trials: int) -> None:
    p.add_argument("--model", default="paper",
                   help=f"a shipped model ({', '.join(_shipped_models())}; default paper) or a model file")
    p.add_argument("--protocol-file", default=None, help="protocol file (default: the model's own)")
    p.add_argument("--age", default=None, help="model variant: the age in months (5, 7, 10; iowa's default 7, "
                                                  "paper's 10: its IOWA elements at that age)")
    p.add_argument("--trials", type=int, default=trials, help=f"noisy trials (default {trials})")
    p.add_argument("--seed", type=int, default=None, help="trial k uses noise default_rng([seed, k]); default 0")
    p.add_argument("--batch", type=int, default=500, help="trials integrated together")
    p.add_argument("--device", default="numpy",
                   help="numpy (default), or a torch device: cpu, cuda, cuda:N (same noise, same trials)")
    p.add_argument("--torch-threads", type=int, default=1,
                   help="torch's CPU threads for --device cpu (1: fastest for these small per-step tensors)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model parameter")
    p.add_argument("--gate-edge-ms", type=int, default=None, metavar="T",
                   help="opt-in, a negative result (it builds the cue into the inputs): the edge input "
                        "only while the flow input is on or T ms after it (cue_inputs.gate_edge_by_flow; default off)")
    p.add_argument("--trace-ms", type=int, default=None, metavar="T",
                   help="opt-in, a negative result (a held input cues by construction; the cueing "
                        "model's memory trace replaces it): where an edge and a flow input coincide, "
                        "a flow input there held T ms past their overlap, not cut when the hand goes "
                        "(cue_inputs.coincidence_trace; default off)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr (it shows on a terminal)")


def _shipped_models() -> list[str]:
    from .spec import MODELS_DIR

    return sorted(f.stem for f in MODELS_DIR.glob("*.toml") if not f.name.endswith(".protocol.toml"))


def _shipped_protocols(only: str | None = None) -> str:
    """The conditions of each shipped model's own protocol file, read from the files (so help cannot go stale)."""
    from .spec import MODELS_DIR, read_table

    parts = []
    for name in [only] if only else _shipped_models():
        try:
            names = ", ".join(read_table(MODELS_DIR / f"{name}.protocol.toml").get("protocols", {}))
        except SpecError:  # help must come up even then; the run itself names the problem
            names = "?"
        parts.append(names if only else f"{name}: {names}")
    return "; ".join(parts)


def _simulate_entry(args: argparse.Namespace) -> int:
    args.seed_given = args.seed is not None
    args.seed = 0 if args.seed is None else args.seed
    return cmd_simulate(args)
