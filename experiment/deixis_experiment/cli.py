"""`deixis experiment`: the paper's three scenarios through the whole pipeline, beside the paper's numbers."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from deixis_proto import info_key
from deixis_runtime import Bus
from deixis_runtime.angles import parse_angle
from deixis_runtime.logsetup import setup_logging

from .launcher import ServiceFailed, processes, wait_live
from .paper import BALL_ANGLE_RAD, INCONGRUENT_POINT_RAD, SCENARIOS, TWO_OBJECTS
from .report import order_ok, table, to_jsonable
from .runner import STAGES, ExperimentConfig, Run, viewer_settings

log = logging.getLogger("deixis.experiment")
VIEWER_URL = "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy"


def _wait_for_interrupt() -> None:
    import threading

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    stop.wait()


def parse_settings(items: list[str], check: bool = True) -> dict[str, dict[str, Any]]:
    """`--set fields.seed=3 --set robot_sim.frame_rate_hz=15`
    -> {'fields': {'seed': '3'}, 'robot_sim': {'frame_rate_hz': '15'}}.

    With `check`, every service must exist and have the setting, and the value must fit it (ValueError, one
    line naming the --set), so that nothing starts with a setting a service would die on.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, value = item.partition("=")
        service, dot, name = key.partition(".")
        if not (eq and dot and service and name):
            raise ValueError(f"--set {item!r}: expected SERVICE.SETTING=VALUE, e.g. fields.seed=3")
        out.setdefault(service, {})[name] = value
    if check:
        for service, values in out.items():
            check_settings(service, values)
    return out


def check_settings(service: str, values: dict[str, Any]) -> None:
    """ValueError (one line) unless `service` exists, has every key of `values`, and each value fits."""
    from deixis_runtime import registry
    from deixis_runtime.config import ConfigError, flat_fields, replace

    try:
        cls = registry.load_service(service)
    except KeyError:
        known = ", ".join(registry.service_names(include_optional=True))
        raise ValueError(f"--set {service}.…: no service named {service!r} (known: {known})") from None
    known_keys = {name for name, _, _ in flat_fields(cls.config_cls)}
    for key, value in values.items():
        if key not in known_keys:
            raise ValueError(f"--set {service}.{key}={value}: {service} has no setting {key!r} "
                             f"(`deixis service {service} --help` lists them)")
    try:
        replace(cls.config_cls(), **values)
    except ConfigError as e:
        raise ValueError(f"--set {service}: {e}") from None


def pick_model(flag: str | None, settings: dict[str, dict[str, Any]]) -> str:
    """The fields model the run uses: --model, else `--set fields.model=...`, else the paper's. Why one name
    and not either: the runner reads the model for the protocol's window and the landing's meaning (a 2-D
    model's own target against the paper model's snap), so both spellings must agree, or the run stops
    (ValueError) before anything starts. A model that cannot be loaded is refused here too, the shipped ones named."""
    from deixis_fields.spec import MODELS_DIR, ModelSpec, SpecError

    given = settings.get("fields", {}).get("model")
    if flag is not None and given is not None and str(given) != flag:
        raise ValueError(f"--model {flag} and --set fields.model={given} disagree: give one")
    model = flag if flag is not None else str(given) if given is not None else "paper"
    try:
        ModelSpec.load(model)
    except (SpecError, OSError) as e:
        shipped = sorted(f.stem for f in MODELS_DIR.glob("*.toml") if not f.name.endswith(".protocol.toml"))
        raise ValueError(f"--model {model}: {str(e).splitlines()[0]} (shipped: {', '.join(shipped)})") from None
    settings.setdefault("fields", {})["model"] = model
    return model


def _viewer_url(bus: Bus) -> str:
    """The page the viewer really serves (its ports may be moved with --set viewer.web_port=...), from its info."""
    for info in bus.query(info_key("viewer", bus.prefix), timeout_s=2.0):
        if info.get("web_url"):
            return str(info["web_url"])
    return VIEWER_URL


def cmd_experiment(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, "experiment")
    if args.task != "paper":  # a task the lab adds (lab/pyproject.toml's deixis.experiment_tasks): cueing
        from deixis_runtime import registry

        return int(registry.load(registry.EXPERIMENT_TASKS, args.task)(args))
    scenarios = tuple(s for s in args.scenarios.split(",") if s)
    known = (*SCENARIOS, TWO_OBJECTS)
    unknown = [s for s in scenarios if s not in known]
    if unknown or not scenarios:
        sys.stderr.write(f"deixis experiment: unknown scenario(s) {unknown}; known: {', '.join(known)}\n")
        return 2
    try:
        settings = parse_settings(args.set)
        ball, point = parse_angle(args.ball_angle, "--ball-angle"), parse_angle(args.point_angle, "--point-angle")
    except ValueError as e:
        sys.stderr.write(f"deixis experiment: {e}\n")
        return 2
    args.trials = 1 if args.trials is None else args.trials
    if not 0.0 <= args.vary_scene <= 1.0:
        sys.stderr.write("deixis experiment: --vary-scene must be a level in [0, 1]\n")
        return 2
    if args.trials < 1:
        sys.stderr.write("deixis experiment: --trials must be >= 1\n")
        return 2
    try:
        model = pick_model(args.model, settings)
    except ValueError as e:
        sys.stderr.write(f"deixis experiment: {e}\n")
        return 2
    out = Path(args.out) if args.out else None
    cfg = ExperimentConfig(scenarios=scenarios, trials=args.trials, seed=args.seed, ball_angle_rad=ball,
                           point_angle_rad=point, duration_s=args.duration_s, out=out, viewer=args.viewer,
                           settings=settings, vary_scene=args.vary_scene, model=model)
    if out:
        out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    results: list[dict[str, Any]] = []
    noise_method, current = None, None
    progress = progress_line(args.no_progress, t0)
    try:
        with processes(out / "logs" if out else None) as (launcher, bus):
            run = Run(cfg, launcher, bus)
            run.progress = progress
            progress(f"starting {', '.join(STAGES)}" + (", viewer" if viewer_settings(cfg) else "")
                     + f"; then {len(scenarios)} scenario(s) of {cfg.trials} trial(s)")
            run.start_stages()
            if cfg.viewer == "serve":
                wait_live(bus, ["viewer"], 60, launcher)
                url = _viewer_url(bus)
                sys.stderr.write(f"live viewer: {url}\n")
            for i, name in enumerate(scenarios):
                current = name
                progress(f"scenario {name} ({i + 1} of {len(scenarios)}): {cfg.trials} trial(s), seed {cfg.seed}")
                results.append(run.scenario(name))
                noise_method, current = run.noise_method, None
                progress(f"{name}: done, median onset {_median(results[-1])}")
            if cfg.viewer == "serve":
                sys.stderr.write(f"done; the viewer stays up at {url} until Ctrl-C\n")
                _wait_for_interrupt()
    except ServiceFailed as e:
        sys.stderr.write(f"deixis experiment: a service failed: {e}\n")
        return 1
    except KeyboardInterrupt:  # Ctrl-C: keep what finished, say where it is, no traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the writing short
        summary = _summary(results, cfg, noise_method, t0, ball, point)
        summary.update(partial=True, interrupted_in=current)
        where = "no --out: nothing written"
        if out:
            (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
            where = f"{out / 'summary.json'} (partial)"
        during = f" during {current}" if current else ""
        sys.stderr.write(f"deixis experiment: interrupted{during}; {len(results)} of {len(scenarios)} scenario(s) "
                         f"finished: {', '.join(r['scenario'] for r in results) or 'none'}; {where}\n")
        return 130
    summary = _summary(results, cfg, noise_method, t0, ball, point)
    if out:
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(table(results))
        print(f"\norder congruent < object < incongruent: {summary['order_congruent_object_incongruent']}; "
              f"wall time {summary['wall_s']:.1f} s" + (f"; results in {out}/" if out else ""))
    return 0


def _summary(results: list[dict[str, Any]], cfg: ExperimentConfig, noise_method: str | None, t0: float,
             ball: float, point: float) -> dict[str, Any]:
    summary = {"scenarios": results, "order_congruent_object_incongruent": order_ok(results),
               "wall_s": time.monotonic() - t0, "seed": cfg.seed, "noise_method": noise_method, "trials": cfg.trials,
               "ball_angle_rad": ball, "point_angle_rad": point, "vary_scene": cfg.vary_scene, "partial": False}
    return dict(to_jsonable(summary))


def _median(result: dict[str, Any]) -> str:
    median = result["onset"].get("median")
    return "none (no saccade)" if median is None else f"{median:.0f} steps"


def progress_line(quiet: bool, t0: float) -> Callable[[str], None]:
    """A line on stderr per step of the run, stamped with the seconds since the start (nothing with --no-progress)."""
    def write(line: str) -> None:
        if not quiet:
            sys.stderr.write(f"[{time.monotonic() - t0:5.0f} s] {line}\n")
            sys.stderr.flush()
    return write


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("experiment", help="the paper's three scenarios through the whole pipeline")
    from deixis_runtime import registry

    p.add_argument("--task", choices=("paper", *registry.names(registry.EXPERIMENT_TASKS)), default="paper",
                   help="paper: the --scenarios below; cueing: the infant pointing-cueing task (the paper's proposed "
                        "test), every cue kind, SOA and congruence, --trials a cell (default 4 for it)")
    p.add_argument("--age", default=None, help="cueing: the paper model's age in months (fields variant; "
                                                "default the model file's)")
    p.add_argument("--scenarios", default=",".join(SCENARIOS),
                   help="comma-separated: object,congruent,incongruent (the paper's, the default) and "
                        "two_objects (the person points at one ball, then at another)")
    p.add_argument("--trials", type=int, default=None,
                   help="trials per scenario (new noise seed each; default 1), or per cueing cell (default 4)")
    p.add_argument("--seed", type=int, default=0, help="seed of trial 0; trial k uses seed + k")
    p.add_argument("--model", default=None, metavar="NAME",
                   help="the fields model: paper (the default, the paper's 1-D polar space; robot_sim snaps each "
                        "saccade to the seen object) or retina (2-D azimuth x elevation; the eyes go to the "
                        "model's own target, no snap, so the landing error is the model's); the same as "
                        "--set fields.model=NAME")
    p.add_argument("--ball-angle", default="-2pi/3", help=f"ball's image angle (default {BALL_ANGLE_RAD:.4f})")
    p.add_argument("--point-angle", default="-pi/6",
                   help=f"pointed angle in incongruent (default {INCONGRUENT_POINT_RAD:.4f})")
    p.add_argument("--duration-s", type=float, default=None,
                   help="sim time per trial, and the window at which a trial without a saccade is censored, for "
                        "the pipeline and the field model it is paired with alike (default: the fields "
                        "protocol's t_max, 3 s for the paper's scenarios)")
    p.add_argument("--vary-scene", type=float, nargs="?", const=1.0, default=0.0, metavar="LEVEL",
                   help="vary each trial's scene within its scenario (robot_sim's vary_scene; LEVEL in ]0, 1], "
                        "1 without one): camera noise, the person's arm and timing, the ball a few px, trial k's "
                        "drawn from default_rng([seed, k, stream]); default off (every trial the same scene)")
    p.add_argument("--out", default=None, help="folder for summary.json, Figure-2 PNGs, records and logs")
    p.add_argument("--set", action="append", default=[], metavar="SERVICE.KEY=VALUE",
                   help="a service setting, e.g. --set fields.model=paper (repeatable)")
    p.add_argument("--viewer", choices=("off", "save", "serve"), default="save",
                   help="save: record the run to OUT/deixis.rrd (`deixis view OUT/deixis.rrd` serves it); serve: "
                        "live web viewer (also recorded with --out; ports: --set viewer.web_port=N --set "
                        "viewer.grpc_port=N --set viewer.bind_ip=ADDR); off: none")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress lines on stderr (by default one per scenario and per finished trial)")
    p.add_argument("--log-level", default="WARNING", help="DEBUG, INFO, WARNING or ERROR (default WARNING)")
    p.set_defaults(func=cmd_experiment)
