"""The field model's studies as `deixis fields` sub-commands: `sweep` (the object and the pointed place over a
grid, or the object over the image's places) and `infer` (simulation-based inference of the paper model). The
product's `deixis fields` (simulate, cueing, params) adds these through the `deixis.fields_commands` entry point
where the lab is installed; they reuse its argument groups and its model loading, so both read the same flags.

    deixis fields sweep --objects='-5*pi/6,-2*pi/3,-pi/3' --pointing='none,-2*pi/3,-pi/6' --trials 100 --plot s.png
    deixis fields sweep --trials 100 --ray --chunk 50 --stream sweep.jsonl    # on a local Ray; rerun: resumes
    deixis fields sweep --grid-px 40 --model paper,retina --plot places.png
    deixis fields infer --help
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from deixis_fields import cli as fcli
from deixis_fields.spec import SpecError


def register(sub: Any) -> None:
    """Add `sweep` and `infer` to `deixis fields`' sub-commands."""
    w = sub.add_parser("sweep", help="move the object and the pointed place over a grid; onsets and landings")
    w.add_argument("--objects", default="-5*pi/6,-2*pi/3,-pi/3,-pi/6",
                   help="object positions, comma-separated (rad for `paper`; expressions of pi; none: no object); "
                        "write --objects=-2*pi/3,... (with '=': a value that starts with '-')")
    w.add_argument("--pointing", default="none,-5*pi/6,-2*pi/3,-pi/2,-pi/3,-pi/6",
                   help="pointed places, comma-separated (none: nobody points); --pointing=none,-pi/6,...")
    w.add_argument("--template", default="congruent", metavar="NAME",
                   help="protocol whose object and edge/flow stimuli are moved (their timing is kept; default "
                        "congruent, of the paper model's: " + fcli._shipped_protocols("paper") + ")")
    fcli._trial_args(w, trials=100)
    fcli._executor_args(w)
    w.add_argument("--plot", default=None, help="draw the two grids (onset median, share to the object) as PNG")
    w.add_argument("--grid-px", type=int, default=0, metavar="PX",
                   help="instead: the object alone at every PX px over the 320x240 image, for each model of "
                        "--model (comma-separated, e.g. paper,retina); saccade share and latency per place")
    w.set_defaults(func=_sweep_entry)
    from .inference import add_parser as add_infer  # `infer`: sbi on the paper model (the lab extra)

    add_infer(sub)


def _sweep_entry(args: argparse.Namespace) -> int:
    args.seed = 0 if args.seed is None else args.seed
    return cmd_sweep(args)


def cmd_sweep(args: argparse.Namespace) -> int:
    from deixis_fields.trial import TrialSetup

    from .sweep import format_grid, parse_positions, plot_grid, sweep, sweep_protocols, to_json

    if args.grid_px:  # the object over a grid of image places, one model or several (place_sweep.py)
        from .place_sweep import sweep_places_command

        return sweep_places_command(args)
    try:
        model, protocols = fcli._model(args)
        space = model.resolve()["space"]
        from deixis_runtime.angles import parse_angle  # the one angle syntax of every CLI

        objects = parse_positions(args.objects, "--objects", space["min"], space["max"], parse_angle)
        pointings = parse_positions(args.pointing, "--pointing", space["min"], space["max"], parse_angle)
        sweep_protocols(protocols, args.template, objects, pointings)  # a bad template fails before any trial
        fcli._check_run(args)
    except SpecError as exc:
        sys.stderr.write(f"deixis fields sweep: {exc}\n")
        return 2
    from tqdm import tqdm

    total = args.trials * len(objects) * len(pointings)
    with tqdm(total=total, unit="trial", file=sys.stderr, disable=args.no_progress or None) as bar:
        setup = TrialSetup(model, protocols, args.seed, batch=args.batch, device=args.device)
        ran = None
        if args.ray is None and args.stream is None:
            cells = sweep(setup, objects, pointings, args.trials, args.template, bar.update)
        else:
            done = fcli.on_executor("sweep", args, lambda ex: sweep(
                setup, objects, pointings, args.trials, args.template, bar.update, ex, args.chunk, args.stream))
            if isinstance(done, int):
                return done
            cells, ran = done
    out: dict[str, Any] = {"model": model.name, "template": args.template, "trials": args.trials,
                           "seed": args.seed, "noise_method": setup.noise_method, "objects": objects,
                           "pointing": pointings, "cells": to_json(cells)}
    if ran is not None:
        out["executor"] = ran
    if args.plot:
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out), flush=True)
    else:
        print(f"{model.name} sweep from {args.template!r}: {args.trials} trials a cell, seed {args.seed}\n"
              + format_grid(cells, objects, pointings), flush=True)
    if args.plot:
        return fcli._write_plot("sweep", args.plot, lambda: plot_grid(
            cells, objects, pointings, args.plot,
            f"{model.name}, template {args.template}: {args.trials} trials a cell, seed {args.seed}"))
    return 0


