"""`deixis experiment --task cueing`: the pointing-cueing task through the pipeline, beside the field model.

The shell of cueing.py: it starts the services (one process each, a real router), runs every condition in
lock-step (the fields run models/cueing.toml, the model fitted to this task, unless --model says otherwise), and
prints the field model's table twice: from the pipeline's trials, and from the field model's
own protocols for the same cells, trials and seeds (cheap: a few seconds), so a gap between the two rows of a
cell is what the robot's front end (rendering, perception, features, gesture networks) did to the cue.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

from deixis_fields.cueing import format_table, to_json

from .cli import parse_settings, progress_line
from .cueing import FIELDS, MODEL, PERCEPTION, field_model, readout_table, run_task, tabulate
from .launcher import ServiceFailed, processes
from .report import to_jsonable
from .runner import ExperimentConfig, Run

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
