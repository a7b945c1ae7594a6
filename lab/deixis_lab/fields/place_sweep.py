"""A sweep of the object's place over the image (`deixis fields sweep --grid-px PX`), for 1-D and 2-D models.

Why: the paper's space is the polar angle around the image centre, so its fovea is a direction: an object
straight below the gaze (angle −π/2) is "fixated" however far out it lies, and never a saccade target. The
retina model's space is the image itself (degrees of visual angle), its fovea a disk. Moving one object over a
grid of image places (every PX pixels of robot_sim's 320 × 240 image, nobody pointing) and counting, per
place, how often the first saccade comes and how late shows both: the paper model's blind column below the
centre, and the retina model's small foveal disk in its place.

Each place is a condition made from the model's `object` protocol (its timing kept, its object stimulus moved):
for a 1-D polar model (`paper`) the place's image angle, atan2(y_up, x), where that angle lies in the model's
space (the lower half of the image; elsewhere the place is outside its space and left out); for a 2-D model
(`retina`) the place in degrees (retina.image_to_degrees). Every place runs trials 0..N−1 of one seed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields.figure import save_figure
from deixis_fields.retina import image_to_degrees
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup, run_condition

WIDTH_PX, HEIGHT_PX = 320, 240  # robot_sim's camera (the paper's image size)


def image_places(step_px: int, width: int = WIDTH_PX, height: int = HEIGHT_PX) -> list[tuple[float, float]]:
    """Places (x right, y up, pixels from the image centre) every step_px, at least 10 px inside the image:
    columns at whole steps (x = 0, straight below and above the gaze, among them), rows half a step off the
    horizontal midline (no place on the boundary of the paper's half-plane); rows top to bottom."""
    nx = int((width / 2 - 10) // step_px)
    ny = int((height / 2 - 10) / step_px - 0.5) + 1  # rows on each side
    xs = [float(step_px * k) for k in range(-nx, nx + 1)]
    ys = [step_px * (k + 0.5) for k in range(ny - 1, -ny - 1, -1)]
    return [(x, y) for y in ys for x in xs]


@dataclass(frozen=True)
class PlaceCell:
    """One place: how many first saccades came, how late, how far from the object they landed."""

    x_px: float
    y_px: float
    trials: int
    saccades: int
    onset_median: float
    landing_error_deg: float  # 2-D models: median distance of the landing from the object, degrees


def _position(model: ModelSpec, x: float, y: float) -> dict[str, float] | None:
    """The object stimulus's keys for a place, or None where the place is outside the model's space."""
    space = model.model().space
    if space.samples_y:
        az, el = image_to_degrees(x, y)
        return {"position": az, "y": el}
    angle = math.atan2(y, x)
    return {"position": angle} if space.min <= angle <= space.max else None


def place_sweep(setup: TrialSetup, places: list[tuple[float, float]], trials: int, template: str = "object",
                progress: Callable[[int], Any] | None = None) -> list[PlaceCell | None]:
    """Every place of `places`, `trials` trials each (None where it lies outside the model's space)."""
    table = setup.protocols.data["protocols"][template]
    data = copy.deepcopy(setup.protocols.data)
    names: list[str | None] = []
    for x, y in places:
        keys = _position(setup.model, x, y)
        if keys is None:
            names.append(None)
            continue
        stimuli = [{**s, **keys} if s["input"] == "object" else dict(s) for s in table["stimuli"]
                   if s["input"] not in ("edge", "flow")]
        name = f"place {x:+.0f},{y:+.0f} px"
        data["protocols"][name] = {"t_max": table["t_max"], "stimuli": stimuli, "doc": f"from {template}"}
        names.append(name)
    grid = dataclasses.replace(setup, protocols=ProtocolSpec(data, source=setup.protocols.source,
                                                             params=dict(setup.protocols.params)))
    cells: list[PlaceCell | None] = []
    for (x, y), cond in zip(places, names, strict=True):
        if cond is None:
            cells.append(None)
            continue
        r = run_condition(grid, cond, trials, progress)
        sacc = r.onset >= 0
        err = math.nan
        if r.landing_y is not None and sacc.any():
            az, el = image_to_degrees(x, y)
            err = float(np.median(np.hypot(r.landing[sacc] - az, r.landing_y[sacc] - el)))
        cells.append(PlaceCell(x, y, trials, int(sacc.sum()),
                               float(np.median(r.onset[sacc])) if sacc.any() else math.nan, err))
    return cells


def to_json(cells: list[PlaceCell | None]) -> list[dict[str, Any] | None]:
    return [None if c is None else {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                    for k, v in dataclasses.asdict(c).items()} for c in cells]


def plot_places(results: dict[str, list[PlaceCell | None]], places: list[tuple[float, float]], path: str | Path,
                title: str = "") -> Path:
    """Per model a row of two maps over the image: the share of trials with a saccade, the median onset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs, ys = sorted({p[0] for p in places}), sorted({p[1] for p in places}, reverse=True)
    half = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 20.0
    fig, axes = plt.subplots(len(results), 2, figsize=(11, 3.6 * len(results)), squeeze=False)
    for row, (model, cells) in enumerate(results.items()):
        by = {(c.x_px, c.y_px): c for c in cells if c is not None}
        rate = np.full((len(ys), len(xs)), np.nan)
        onset = np.full((len(ys), len(xs)), np.nan)
        for (i, y), (j, x) in ((iy, jx) for iy in enumerate(ys) for jx in enumerate(xs)):
            c = by.get((x, y))
            if c is not None:
                rate[i, j], onset[i, j] = 100.0 * c.saccades / c.trials, c.onset_median
        for ax, values, name, cmap, (lo, hi) in (
                (axes[row, 0], rate, "first saccades (% of trials)", "viridis", (0.0, 100.0)),
                (axes[row, 1], onset, "median onset (steps = ms)", "magma_r", (1500.0, 200.0))):
            ax.set_facecolor("#dddddd")  # grey: outside the model's space
            # (lo, hi): dark to light, so digits on the dark half are white
            im = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=min(lo, hi), vmax=max(lo, hi),
                           aspect="equal", extent=(xs[0] - half, xs[-1] + half, ys[-1] - half, ys[0] + half))
            for (i, j), v in np.ndenumerate(values):
                if math.isfinite(v):
                    ax.text(xs[j], ys[i], f"{v:.0f}", ha="center", va="center", fontsize=7,
                            color="white" if (v - lo) / (hi - lo) < 0.5 else "black")
            ax.plot([0], [0], "+", color="red", ms=12, mew=2)
            ax.set_title(f"{model}: {name}", fontsize=9)
            ax.set_xlabel("object x (px from the image centre)")
            ax.set_ylabel("object y, up (px)")
            fig.colorbar(im, ax=ax, pad=0.02)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def sweep_places_command(args: Any) -> int:
    """`deixis fields sweep --grid-px PX [--model paper,retina] [--trials N] [--plot P] [--json]`."""
    import json
    import sys

    from deixis_fields.spec import SpecError

    if args.grid_px < 10:
        sys.stderr.write("deixis fields sweep: --grid-px must be >= 10\n")
        return 2
    places = image_places(args.grid_px)
    results: dict[str, list[PlaceCell | None]] = {}
    out: dict[str, Any] = {"grid_px": args.grid_px, "trials": args.trials, "seed": args.seed, "template": "object",
                           "places_px": places, "models": {}}
    for name in args.model.split(","):
        try:
            model = ModelSpec.load(name.strip(), variant=args.age)
            protocols = ProtocolSpec.load(model.source.replace(".toml", ".protocol.toml"))
        except SpecError as exc:
            sys.stderr.write(f"deixis fields sweep: {exc}\n")
            return 2
        setup = TrialSetup(model, protocols, args.seed, batch=args.batch)
        results[model.name] = place_sweep(setup, places, args.trials)
        out["models"][model.name] = to_json(results[model.name])
        if not args.json:
            print(f"{model.name}: first saccades per place (x, y px from the centre: saccades/trials, median onset)")
            for c in results[model.name]:
                if c is not None:
                    print(f"  {c.x_px:+5.0f} {c.y_px:+5.0f}: {c.saccades:3d}/{c.trials}  {c.onset_median:6.0f}")
    if args.plot:
        plot_places(results, places, args.plot, f"object alone at each place, {args.trials} trials a place, "
                                                f"seed {args.seed}; red +: the gaze; grey: outside the space")
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out), flush=True)
    return 0
