"""`deixis gestures make-dataset | train | evaluate`: from simulated gestures to shipped weights and figures.

Why lazy imports: every `deixis` invocation registers every sub-command, and torch and MuJoCo take seconds to
import; they load only when a gestures command actually runs.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_DATA = "data/gestures/default"
DEFAULT_WEIGHTS = "data/gestures/weights"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("gestures", help="gesture networks: make-dataset, train, evaluate")
    sub = p.add_subparsers(dest="gestures_command", required=True)

    d = sub.add_parser("make-dataset", help="render randomised pointing gestures and compute their features")
    d.add_argument("--out", default=DEFAULT_DATA, help="dataset path without suffix (.npz + .json)")
    d.add_argument("--actors", type=int, default=12, help="distinct actors")
    d.add_argument("--first-actor", type=int, default=0, help="id of the first actor (build a dataset in parts)")
    d.add_argument("--gestures-per-actor", type=int, default=22, help="pointing gestures per actor")
    d.add_argument("--negatives-per-actor", type=int, default=2, help="no-hand and rest clips per actor")
    d.add_argument("--eye-negatives-per-actor", type=int, default=2,
                   help="clips per actor with the eyes turned away (after a saccade, the ball fixated)")
    d.add_argument("--fps", type=float, default=30.0, help="camera frame rate of the clips")
    d.add_argument("--transport-frames", type=int, default=5, help="transport frames kept per clip")
    d.add_argument("--workers", type=int, default=1, help="rendering processes")
    d.add_argument("--spread", type=float, default=1.0,
                   help="domain randomisation: the actors' and scenes' ranges this many times as wide (>= 1)")
    d.add_argument("--seed", type=int, default=0, help="seed of the actors, gestures and scenes drawn")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=_clean(_make_dataset))

    t = sub.add_parser("train", help="train the edge-NN and the flow-NN on a dataset and write weights")
    _training_args(t)
    t.add_argument("--out", default=DEFAULT_WEIGHTS, help="weights folder (edge.pt, flow.pt, pointer.json)")
    t.add_argument("--flow-from", default=None, metavar="SET",
                   help="take the flow net and its threshold from this weight set (a packaged name such as paper, "
                        "or a folder), train the edge net alone: for a set of hold frames only")
    t.add_argument("--workers", type=int, default=1,
                   help="processes that train the members of a mean net (--grid-members) side by side")
    t.set_defaults(func=_clean(_train))

    e = sub.add_parser("evaluate", help="held-out figures: actor folds, angle band, lighting/background family")
    e.add_argument("--folds", type=int, default=3, help="actor folds: each fold's actors are held out once")
    e.add_argument("--no-controls", action="store_true", help="skip the shuffled-label control")
    e.add_argument("--weights", default=None,
                   help="score these weights on the whole dataset (no training; 'shipped' for the shipped ones)")
    e.add_argument("--save", default=None, help="also write the figures to this JSON file")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.add_argument("--only-fold", type=int, default=None,
                   help="run this fold alone (0-based; separate processes' folds add up to the whole)")
    e.add_argument("--save-weights", default=None,
                   help="also write each fold's trained weights to DIR/fold<k> (with its held-out actors)")
    _training_args(e)
    e.set_defaults(func=_clean(_evaluate))

    lim = sub.add_parser("limits", help="what limits the edge net on unseen actors: data, size, loss (train vs unseen)")
    lim.add_argument("--unseen", nargs="+", default=None,
                     help="parts of actors the training parts do not hold: the test set, read once per chosen variant")
    lim.add_argument("--validation", nargs="+", default=None,
                     help="parts of other unseen actors, to choose variants on (so the test set is not tuned to)")
    lim.add_argument("--variant", action="append", default=None, metavar="JSON",
                     help='one variant as JSON: TrainConfig fields over the flags\' config, and optionally '
                          '"data_share" (the first share of the training actors) and "ensemble" (nets averaged); '
                          'repeatable (default: one variant, {})')
    lim.add_argument("--save", default=None, help="also write the figures to this JSON file")
    lim.add_argument("--score", action="append", default=None, metavar="SET",
                     help="also read this trained weight set's edge net (a packaged name or a folder; repeatable) on "
                          "the held-out sets, without training")
    lim.add_argument("--save-weights", default=None,
                     help="also write each variant's edge nets to DIR/<k>/edge<m>.pt (variant k, its net m)")
    _training_args(lim)
    lim.set_defaults(func=_clean(_limits))

    c = sub.add_parser("combine", help="one weight set from edge nets already trained (limits --save-weights): "
                                       "their mean, the threshold calibrated")
    c.add_argument("--nets", nargs="+", required=True, help="single grid edge nets (.pt with their .json sidecars)")
    c.add_argument("--data", nargs="+", required=True,
                   help="the nets' training parts: the edge threshold is calibrated on their quiet frames")
    c.add_argument("--flow-from", default="paper", metavar="SET",
                   help="the weight set whose flow net and threshold the new set takes (default paper)")
    c.add_argument("--mirror-mean", action="store_true", help="read each frame mirrored too (networks.py)")
    c.add_argument("--out", required=True, help="weights folder (edge.pt, flow.pt, pointer.json)")
    c.set_defaults(func=_clean(_combine))

    s = sub.add_parser("scenes", help="the edge net's per-frame error on the paper's own pointing scenarios")
    s.add_argument("--weights", action="append", default=None, metavar="NAME=DIR",
                   help="a set of weights to read the frames with (repeatable; DIR 'shipped' for the shipped "
                        "ones; default: shipped=shipped)")
    s.add_argument("--scenarios", default="congruent,incongruent", help="comma-separated robot_sim scenarios")
    s.add_argument("--seed", type=int, default=0, help="the trial's seed (trial k of a run: seed + k)")
    s.add_argument("--varied", type=int, default=0,
                   help="also trials 0..N-1 with the scene varied as `deixis experiment --vary-scene` varies it")
    s.add_argument("--level", type=float, default=1.0, help="the variation's level (--vary-scene LEVEL)")
    s.add_argument("--save", default=None, help="also write the figures to this JSON file")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_clean(_scenes))


def _clean(fn):
    """Bad input (a missing dataset, a bad setting) ends with one line on stderr and exit status 2."""

    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except (FileNotFoundError, ValueError) as e:
            sys.stderr.write(f"deixis gestures {args.gestures_command}: {e}\n")
            return 2

    return run


TRAIN_FLAGS = ("schedule", "epochs", "lr", "seed")  # spelled out; every other TrainConfig field is generic


def _training_args(p: argparse.ArgumentParser) -> None:
    """What every training command reads: its dataset parts, then the training config's flags (`_train_args`).

    Why one home: `train`, `evaluate` and `limits` each train nets on parts of a dataset and had the same
    block written out."""
    p.add_argument("--data", nargs="+", default=[DEFAULT_DATA],
                   help="dataset parts (concatenated; build them with make-dataset --first-actor)")
    _train_args(p)


def _train_args(p: argparse.ArgumentParser) -> None:
    """The schedule's main flags, then one flag per remaining `TrainConfig` field (e.g. `--weight-decay 1e-5`).

    Why generic: the recipe's ablations (README: weight decay, patience, drops, batch sizes) must be
    reproducible from the command line without a flag hand-written for each."""
    from deixis_runtime.config import flat_fields

    from .train_config import TrainConfig

    defaults, paper = TrainConfig(), TrainConfig.paper()
    p.add_argument("--schedule", choices=("early-stop", "paper"), default="early-stop",
                   help=f"early-stop (Adam, validation split by gesture) or paper (online SGD, lr {paper.lr})")
    p.add_argument("--epochs", type=int, default=None,
                   help=f"max epochs (default {defaults.epochs}; paper {paper.epochs})")
    p.add_argument("--lr", type=float, default=None, help=f"learning rate (default {defaults.lr}; paper {paper.lr})")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the weights' initialisation, the validation split and the shuffling")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    for name, _, f in flat_fields(TrainConfig):
        if name not in TRAIN_FLAGS:
            p.add_argument("--" + name.replace("_", "-"), dest=f"train.{name}", default=argparse.SUPPRESS,
                           metavar="VALUE", help=f"{f.metadata.get('help', '')} (default {getattr(defaults, name)})")


def _train_config(args: argparse.Namespace):
    """The chosen schedule's config with the flags given on top; a bad value is one ConfigError line."""
    from deixis_runtime.config import coerce, flat_fields, replace

    from .train_config import TrainConfig

    base = TrainConfig.paper(seed=args.seed) if args.schedule == "paper" else TrainConfig(seed=args.seed)
    types = {name: tp for name, tp, _ in flat_fields(TrainConfig)}
    given = {k.removeprefix("train."): v for k, v in vars(args).items() if k.startswith("train.")}
    overrides = {name: coerce(v, types[name], "--" + name.replace("_", "-")) for name, v in given.items()}
    if args.epochs is not None:
        overrides["epochs"] = args.epochs
    if args.lr is not None:
        overrides["lr"] = args.lr
    return replace(base, **overrides)


def _setup(quiet: bool) -> None:
    import torch

    torch.set_num_threads(1)  # ~10k weights: threads cost more than they give on a shared machine
    logging.basicConfig(level=logging.WARNING if quiet else logging.INFO, format="%(message)s")


def _load(paths: list[str]):
    """One dataset or several parts (e.g. actors 0-39 and 40-79), concatenated; configs listed in order."""
    from .frames import Frames

    loaded = [Frames.load(Path(p)) for p in paths]
    ids = [set(np.unique(f.gesture).tolist()) for f, _ in loaded]
    if sum(len(i) for i in ids) != len(set().union(*ids)):
        raise SystemExit(f"datasets {paths} share gesture ids: build parts with --first-actor")
    frames = Frames.concat([f for f, _ in loaded])
    return frames, (loaded[0][1] if len(loaded) == 1 else {"parts": [c for _, c in loaded], "paths": paths})


def _make_dataset(args: argparse.Namespace) -> int:
    from .dataset import DatasetConfig, make_dataset  # deixis_robot_sim sets MUJOCO_GL before mujoco loads

    _setup(args.quiet)
    cfg = DatasetConfig(actors=args.actors, first_actor=args.first_actor, gestures_per_actor=args.gestures_per_actor,
                        negatives_per_actor=args.negatives_per_actor,
                        eye_negatives_per_actor=args.eye_negatives_per_actor, fps=args.fps,
                        transport_frames=args.transport_frames, workers=args.workers, spread=args.spread,
                        seed=args.seed)
    start = time.perf_counter()
    frames, meta = make_dataset(cfg, progress=not args.quiet)
    frames.save(Path(args.out), meta)
    print(f"{len(frames)} frames of {meta['clips']} clips in {time.perf_counter() - start:.0f} s -> "
          f"{Path(args.out).with_suffix('.npz')}")
    return 0


def _train(args: argparse.Namespace) -> int:
    from .evaluation import fit_pointer

    _setup(args.quiet)
    cfg = _train_config(args)  # a bad flag fails before minutes of loading
    frames, data_cfg = _load(args.data)
    from deixis_gesture_nets.pointer import Pointer

    flow_from = Pointer.load(args.flow_from) if args.flow_from else None
    start = time.perf_counter()
    pointer = fit_pointer(frames, cfg, progress=not args.quiet, flow_from=flow_from, workers=args.workers)
    seconds = time.perf_counter() - start
    from dataclasses import asdict

    pointer.save(Path(args.out), {**pointer.meta, "train": asdict(cfg), "train_seconds": seconds, "dataset": data_cfg,
                                  "dataset_path": str(args.data), "frames": len(frames),
                                  **({"flow_from": args.flow_from} if args.flow_from else {})})
    print(f"trained both nets on {len(frames)} frames in {seconds:.0f} s -> {args.out} "
          f"(thresholds {pointer.thresholds})")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from deixis_gesture_nets.pointer import Pointer

    from .evaluation import SplitConfig, cross_validate, score
    from .report import check_targets, table, weights_table

    _setup(args.quiet)
    cfg = _train_config(args)
    frames, _ = _load(args.data)
    start = time.perf_counter()
    if args.weights:
        folder = None if args.weights == "shipped" else args.weights
        result = {"weights": args.weights, "all": score(Pointer.load(folder), frames, None, SplitConfig())}
    else:
        split = SplitConfig(folds=args.folds, seed=args.seed)
        keep = None
        if args.save_weights:
            from dataclasses import asdict

            def keep(k: int, pointer: Pointer) -> None:
                pointer.save(Path(args.save_weights) / f"fold{k}",
                             {**pointer.meta, "train": asdict(cfg), "dataset_path": str(args.data), "fold": k})

        result = cross_validate(frames, split, cfg, controls=not args.no_controls,
                                progress=not args.quiet, only=args.only_fold, keep=keep)
        result["targets"] = check_targets(result)
    result["seconds"] = time.perf_counter() - start
    if args.save:
        Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        Path(args.save).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    if args.json:
        json.dump(result, sys.stdout, indent=2, sort_keys=True)
        print()
    elif args.weights:
        print(weights_table(result["all"]))
        print(f"({result['seconds']:.0f} s)")
    else:
        print(table(result))
        print(f"({result['seconds']:.0f} s)")
    return 0


def _limits(args: argparse.Namespace) -> int:
    from deixis_runtime.config import replace

    from .limits import run_variant

    _setup(True)
    base = _train_config(args)
    variants = [json.loads(v) for v in (args.variant or ([] if args.score else ["{}"]))]
    if not all(isinstance(v, dict) for v in variants):
        raise ValueError("--variant takes a JSON object")
    if not args.unseen and not args.validation:
        raise ValueError("give --unseen (test) or --validation parts, or both")
    train_frames, _ = _load(args.data)
    held = {name: _load(paths)[0] for name, paths in (("unseen", args.unseen), ("validation", args.validation))
            if paths}
    ids = {name: set(np.unique(f.actor).tolist()) for name, f in {"training": train_frames, **held}.items()}
    for a, b in (("training", "unseen"), ("training", "validation"), ("validation", "unseen")):
        shared = ids.get(a, set()) & ids.get(b, set())
        if shared:
            raise ValueError(f"the {b} parts share actors with the {a} parts: {sorted(shared)[:5]}")
    rows: list[dict] = []
    result = {"data": args.data, "unseen": args.unseen or [], "validation": args.validation or [], "variants": rows}
    if args.score:
        from .limits import score_weights

        result["scored"] = [score_weights(folder, held) for folder in args.score]
        for s in result["scored"]:
            sys.stderr.write(f"{s['weights']}: " + " ".join(f"{name} {v['median_deg']:.2f}" for name, v in
                                                             s["whole"].items()) + " deg\n")
    for k, v in enumerate(variants):
        given = dict(v)
        share, ensemble = float(v.pop("data_share", 1.0)), int(v.pop("ensemble", 1))
        cfg = replace(base, **v)
        keep = None if args.save_weights is None else Path(args.save_weights) / str(k)
        row = {"variant": given, **run_variant(train_frames, held.get("unseen"), cfg, share, ensemble,
                                               validation=held.get("validation"), keep=keep)}
        rows.append(row)
        said = " ".join(f"{name} {(row.get(f'ensemble_{name}') or row['nets'][0][name])['median_deg']:.2f}"
                        for name in ("validation", "unseen", "train") if name in row["nets"][0])
        sys.stderr.write(f"{json.dumps(given)}: hold median (deg) {said} ({row['seconds']:.0f} s)\n")
        if args.save:  # after every variant: a long run stopped early keeps what it finished
            Path(args.save).parent.mkdir(parents=True, exist_ok=True)
            Path(args.save).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    if args.save:  # and once at the end: a run that only scores (--score) has no variant to save after
        Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        Path(args.save).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    json.dump(result, sys.stdout, indent=2, sort_keys=True)
    print()
    return 0


def _combine(args: argparse.Namespace) -> int:
    from deixis_gesture_nets.networks import load
    from deixis_gesture_nets.pointer import Pointer

    from .evaluation import combine

    _setup(True)
    nets = [load(Path(p)) for p in args.nets]
    frames, data_cfg = _load(args.data)
    pointer = combine([n for n, _ in nets], frames, Pointer.load(args.flow_from), mirror_mean=args.mirror_mean)
    pointer.save(Path(args.out), {**pointer.meta, "members": [{"path": p, **m} for p, (_, m) in zip(args.nets, nets,
                                                                                                    strict=True)],
                                  "flow_from": args.flow_from, "dataset": data_cfg, "dataset_path": str(args.data)})
    print(f"{len(nets)} edge nets combined -> {args.out} (thresholds {pointer.thresholds})")
    return 0


def _scenes(args: argparse.Namespace) -> int:
    from deixis_gesture_nets.pointer import Pointer

    from .scenes import paper_gestures

    _setup(True)
    named, folders = {}, {}
    for item in args.weights or ["shipped=shipped"]:
        name, _, folder = item.partition("=")
        if not name or not folder:
            raise ValueError(f"--weights takes NAME=DIR, got {item!r}")
        named[name], folders[name] = Pointer.load(None if folder == "shipped" else folder), folder
    if args.varied < 0 or not 0 < args.level <= 1:
        raise ValueError("--varied >= 0 and --level in ]0, 1] are required")
    start = time.perf_counter()
    result = paper_gestures(named, tuple(s for s in args.scenarios.split(",") if s), seed=args.seed,
                            varied=args.varied, level=args.level)
    result["weights"] = folders
    result["seconds"] = time.perf_counter() - start
    if args.save:
        Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        Path(args.save).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    if args.json:
        json.dump(result, sys.stdout, indent=2, sort_keys=True)
        print()
        return 0
    for scn, per in result["scenarios"].items():
        for name, r in per.items():
            for label, block in (("same scene", r["same"]), ("varied, pooled", r.get("varied_pooled"))):
                if not block:
                    continue
                h = block["hold"]
                vp = h["vs_place"]
                print(f"{scn:12s} {name:10s} {label:15s} hold frames {h['frames']:4d} said {h['said']:4d}  "
                      f"vs place: median |e| {vp.get('median_abs_deg', float('nan')):5.1f}  signed "
                      f"{vp.get('median_signed_deg', float('nan')):+6.1f}  vs label: median |e| "
                      f"{h['vs_label'].get('median_abs_deg', float('nan')):5.1f} deg")
    print(f"({result['seconds']:.0f} s)")
    return 0
