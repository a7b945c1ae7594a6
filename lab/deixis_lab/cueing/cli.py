"""`deixis experiment --task cueing` and `deixis fields cueing`: the pointing-cueing task through the pipeline,
beside the field model, and on the field model alone.

The shell of pipeline.py and study.py. `--task cueing` starts the services (one process each, a real router),
runs every condition in lock-step (the fields run models/cueing.toml, the model fitted to this task, unless
--model says otherwise), and prints the field model's table twice: from the pipeline's trials, and from the
field model's own protocols for the same cells, trials and seeds (cheap: a few seconds), so a gap between the
two rows of a cell is what the robot's front end (rendering, perception, features, gesture networks) did to the
cue.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

from deixis_experiment.cli import parse_settings, progress_line
from deixis_experiment.launcher import ServiceFailed, processes
from deixis_experiment.report import to_jsonable
from deixis_experiment.runner import ExperimentConfig, Run
from deixis_fields import cli as fcli
from deixis_fields.spec import SpecError

from .pipeline import FIELDS, MODEL, PERCEPTION, field_model, readout_table, run_task, tabulate
from .study import format_table, to_json

log = logging.getLogger("deixis.experiment")
DEFAULT_TRIALS = 4  # a cell: 2 cued left, 2 mirrored; 72 trials in all (the machine's cores are shared)


def _config(args: argparse.Namespace) -> ExperimentConfig:
    settings = parse_settings(args.set)
    settings["perception"] = {**PERCEPTION, **settings.get("perception", {})}
    # the cueing model unless --model or --set fields.model names another (its protocol file stays the paper's)
    settings["fields"] = {**FIELDS, **settings.get("fields", {}), **({"model": args.model} if args.model else {})}
    if args.age:
        settings["fields"] = {**settings.get("fields", {}), "variant": str(args.age)}
    out = Path(args.out) if args.out else None
    return ExperimentConfig(scenarios=("cueing",), trials=args.trials, seed=args.seed, out=out,
                            viewer=args.viewer, settings=settings)


def cmd_cueing(args: argparse.Namespace) -> int:
    args.trials = DEFAULT_TRIALS if args.trials is None else args.trials
    if args.trials < 1:
        sys.stderr.write("deixis experiment: --trials must be >= 1\n")
        return 2
    try:
        cfg = _config(args)
    except ValueError as e:
        sys.stderr.write(f"deixis experiment: {e}\n")
        return 2
    if cfg.out:
        cfg.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()

    def progress(c: Any, scored: Any) -> None:
        log.info("%s: latencies %s", c.name, scored[0].tolist())

    try:
        with processes(cfg.out / "logs" if cfg.out else None) as (launcher, bus):
            run = Run(cfg, launcher, bus)
            run.progress = progress_line(args.no_progress, t0)
            run.start_stages()
            scored, details = run_task(run, cfg.trials, cfg.seed, progress=progress)
            noise_method = run.noise_method
    except ServiceFailed as e:
        sys.stderr.write(f"deixis experiment: a service failed: {e}\n")
        return 1
    except KeyboardInterrupt:  # the task's table needs every cell: nothing to keep, but one line, no traceback
        sys.stderr.write("deixis experiment: interrupted; the cueing task's table needs every condition, nothing "
                         "written\n")
        return 130
    wall = time.monotonic() - t0
    cells, effects = tabulate(scored)
    model = str(cfg.settings["fields"].get("model", MODEL))
    ref_cells, ref_effects = field_model(cfg.trials, cfg.seed, args.age, model_name=model)
    age = args.age or "the model file's default"
    summary = to_jsonable({"task": "cueing", "model": model,
                           "trials_per_cell": cfg.trials, "seed": cfg.seed,
                           "noise_method": noise_method, "age": age,
                           "pipeline": to_json(cells, effects), "field_model": to_json(ref_cells, ref_effects),
                           "conditions": details, "wall_s": wall})
    if cfg.out:
        (cfg.out / "cueing.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"the pointing-cueing task, the {model} model (age {age}), {cfg.trials} trials a cell, seed {cfg.seed}\n"
          f"latency: first saccade onset - target onset (model steps); share: first saccades to the target\n")
    print("through the whole pipeline (robot_sim, perception, features, gesture_nets, fields; lock-step)")
    print(format_table(cells, effects))
    print("\nwhat the gesture networks said (frames of every trial of the cell's conditions)")
    print(readout_table(details))
    print("\nthe field model alone, its protocols (idealised inputs), the same cells, trials and noise")
    print(format_table(ref_cells, ref_effects))
    print(f"\nwall time {wall:.0f} s" + (f"; results in {cfg.out}/cueing.json" if cfg.out else ""))
    return 0


def register_fields(sub: Any) -> None:
    """Add `cueing` to `deixis fields`' sub-commands: the task on the field model alone (no pipeline)."""
    c = sub.add_parser("cueing", help="the infant pointing-cueing task (Rohlfing et al. 2012): latency, share and "
                                      "cueing effect per cue kind, SOA and congruence")
    fcli._trial_args(c, trials=100)
    fcli._executor_args(c)
    c.set_defaults(protocol_file=None)
    c.add_argument("--hand", default="goes", help="goes: the hand goes as the target comes (the infants' technique); "
                                                  "stays: it holds its pose (the paper's scenarios)")
    c.add_argument("--plot", default=None, help="draw latency, share and effect per cue kind and SOA as PNG")
    c.set_defaults(func=_fields_cueing_entry)


def _fields_cueing_entry(args: argparse.Namespace) -> int:
    args.seed = 0 if args.seed is None else args.seed
    if args.protocol_file is None:
        from deixis_fields.spec import MODELS_DIR

        args.protocol_file = str(MODELS_DIR / "cueing.protocol.toml")
    return cmd_fields_cueing(args)


def cmd_fields_cueing(args: argparse.Namespace) -> int:
    from deixis_fields.noise import default_noise_method

    from .study import HANDS, plot_cueing, run_cueing

    try:
        model, protocols = fcli._model(args)
        if args.hand not in HANDS:
            raise SpecError(f"--hand must be one of {', '.join(HANDS)}, got {args.hand!r}")
        fcli._check_run(args)
    except SpecError as exc:
        sys.stderr.write(f"deixis fields cueing: {exc}\n")
        return 2
    from tqdm import tqdm

    cells_per_kind = 9  # none: 2 SOAs; every other kind: 2 SOAs x 2 congruences -> 2 + 4 * 4 = 18 cells
    ran = None
    with tqdm(total=args.trials * 2 * cells_per_kind, unit="trial", file=sys.stderr,
              disable=args.no_progress or None) as bar:
        run = dict(hand=args.hand, batch=args.batch, device=args.device, progress=bar.update)
        if args.ray is None and args.stream is None:
            cells, effects = run_cueing(model, protocols, args.trials, args.seed, **run)
        else:
            done = fcli.on_executor("cueing", args, lambda ex: run_cueing(
                model, protocols, args.trials, args.seed, **run, executor=ex, chunk=args.chunk, stream=args.stream))
            if isinstance(done, int):
                return done
            (cells, effects), ran = done
    age = model.variant or "default"
    out = {"model": model.name, "age": age, "hand": args.hand, "trials": args.trials, "seed": args.seed,
           "noise_method": default_noise_method(model), **to_json(cells, effects)}
    if ran is not None:
        out["executor"] = ran
    title = (f"{model.name}, {age} months, the hand {args.hand}: {args.trials} trials a cell, seed {args.seed}")
    if args.plot:
        out["plot"] = str(args.plot)
    print(json.dumps(out) if args.json else f"{title}\n{format_table(cells, effects)}", flush=True)
    if args.plot:
        return fcli._write_plot("cueing", args.plot, lambda: plot_cueing(cells, effects, args.plot, title))
    return 0
