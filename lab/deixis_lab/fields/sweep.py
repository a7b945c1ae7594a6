"""Sweeps past the paper: the object and the pointed place moved over a grid, many noisy trials in each cell.

The paper shows one object position and two pointed places. A sweep asks how the race between the two depends
on where they are: how fast the first saccade comes and where it goes, for every (object, pointing) pair.
Each cell is a condition made from a template condition of the protocol file (default `congruent`): its
`object` stimuli move to the cell's object position, its `edge` and `flow` stimuli to the cell's pointed place;
`None` removes them (no object seen, nobody points). Every cell runs trials 0..N-1 of the same seed, so the
cells differ only by their inputs (common random numbers), and a cell's numbers are those of
`deixis fields simulate` on that condition.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields.executor import Executor, merge_trials, run_header, run_trials, trial_tasks
from deixis_fields.figure import save_figure
from deixis_fields.spec import ProtocolSpec, SpecError, evaluate
from deixis_fields.summary import median_ci
from deixis_fields.trial import TrialSetup, run_condition

POINTING_INPUTS = ("edge", "flow")
CORNER = "object \\ pointing"


def parse_positions(text: str, where: str, lo: float, hi: float,
                    angle: Callable[[str, str], float] | None = None) -> list[float | None]:
    """A comma-separated list of positions (numbers or expressions like `-2*pi/3`, or `none`) within [lo, hi].

    `angle` parses one item (the CLI passes deixis_runtime.angles.parse_angle, the one angle syntax of every
    command: `-2pi/3` too); without it, the model file's expressions."""
    out: list[float | None] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            raise SpecError(f"{where}: empty position in {text!r}")
        if item.lower() == "none":
            out.append(None)
            continue
        try:
            value = angle(item, where) if angle is not None else evaluate(item, {}, where)
        except (SpecError, ValueError):
            raise SpecError(f"{where}: {item!r} is not a position (a number, an expression of pi such as "
                            f"-2*pi/3, or none)") from None
        if not lo <= value <= hi:
            raise SpecError(f"{where}: {item} = {value:.3f} lies outside the model's space [{lo:.3f}, {hi:.3f}]")
        out.append(value)
    return out


def cell_name(obj: float | None, pointing: float | None) -> str:
    def show(v: float | None) -> str:
        return "none" if v is None else f"{v:.4f}"

    return f"sweep object={show(obj)} pointing={show(pointing)}"


def sweep_protocols(protocols: ProtocolSpec, template: str, objects: list[float | None],
                    pointings: list[float | None]) -> ProtocolSpec:
    """The protocol file with one generated condition per (object, pointing) cell, scored on the object."""
    table = protocols.data["protocols"].get(template)
    if table is None:
        raise SpecError(f"{protocols.source}: unknown template protocol {template!r} "
                        f"(known: {', '.join(protocols.names)})")
    stimuli = table.get("stimuli", [])
    inputs = {s["input"] for s in stimuli}
    if "object" not in inputs or not inputs & set(POINTING_INPUTS):
        raise SpecError(f"{protocols.source}: protocols.{template}: a sweep template needs an 'object' stimulus "
                        f"and an 'edge' or 'flow' stimulus to move (it has: {', '.join(sorted(inputs))})")
    tolerance = protocols.condition(template).scoring.tolerance
    data = copy.deepcopy(protocols.data)
    for obj in objects:
        for ptr in pointings:
            moved = []
            for s in stimuli:
                if s["input"] != "object" and s["input"] not in POINTING_INPUTS:
                    moved.append(dict(s))  # e.g. the gaze-change drive: kept as it is
                elif (pos := obj if s["input"] == "object" else ptr) is not None:
                    moved.append({**s, "position": pos})
            scoring = dict(table.get("scoring", {}))
            scoring.pop("competitor", None)
            scoring["target"] = obj if obj is not None else ptr if ptr is not None else 0.0
            if obj is not None and ptr is not None and abs(obj - ptr) > tolerance:
                scoring["competitor"] = ptr
            data["protocols"][cell_name(obj, ptr)] = {"t_max": table["t_max"], "stimuli": moved,
                                                      "scoring": scoring, "doc": f"sweep cell from {template}"}
    return ProtocolSpec(data, source=protocols.source, params=dict(protocols.params))


@dataclass(frozen=True)
class Cell:
    """One grid cell: the first saccades' onset and where they went (shares of all trials)."""

    object: float | None
    pointing: float | None
    trials: int
    saccades: int
    onset_median: float
    onset_ci95: tuple[float, float]
    onset_mean: float
    to_object: float
    to_pointing: float
    elsewhere: float
    no_saccade: float


def _cell(obj: float | None, ptr: float | None, onset: np.ndarray, landing: np.ndarray, tol: float) -> Cell:
    n, sacc = onset.size, onset >= 0
    land = landing[sacc]

    def distance(place: float | None) -> np.ndarray:
        return np.full(land.size, np.inf) if place is None else np.abs(land - place)

    # a landing within the tolerance of both places goes to the nearer one (the object on a tie: congruent)
    d_obj, d_ptr = distance(obj), distance(ptr)
    at_obj, at_ptr = (d_obj <= tol) & (d_obj <= d_ptr), (d_ptr <= tol) & (d_ptr < d_obj)
    on = onset[sacc].astype(float)
    lo, hi = median_ci(on)
    return Cell(obj, ptr, n, int(sacc.sum()), float(np.median(on)) if on.size else math.nan, (lo, hi),
                float(on.mean()) if on.size else math.nan, float(at_obj.sum() / n), float(at_ptr.sum() / n),
                float((~at_obj & ~at_ptr).sum() / n), float((~sacc).sum() / n))


def sweep(setup: TrialSetup, objects: list[float | None], pointings: list[float | None], trials: int,
          template: str = "congruent", progress: Callable[[int], Any] | None = None,
          executor: Executor | None = None, chunk: int | None = None, stream: Path | None = None) -> list[Cell]:
    """Every (object, pointing) cell, `trials` trials each; cells in row-major order (objects, then pointings).

    The setup's protocols give the template, its seed every cell's trials. With an `executor` (executor.py:
    here or on Ray) the cells' trials run as chunks of at most `chunk` trials (default: the setup's batch), all
    at once, the finished ones appended to `stream` (a rerun with the same file resumes); the cells are the same.
    """
    grid = sweep_protocols(setup.protocols, template, objects, pointings)
    on_grid = dataclasses.replace(setup, protocols=grid)
    names = [(obj, ptr, cell_name(obj, ptr)) for obj in objects for ptr in pointings]
    if executor is None:
        results = [run_condition(on_grid, name, trials, progress) for _, _, name in names]
    else:
        size = chunk or setup.batch
        tasks = [trial_tasks(on_grid, name, trials, size) for _, _, name in names]
        header = run_header(setup, what="sweep", template=template, objects=objects, pointing=pointings,
                            trials=trials, chunk=size)
        flat = executor.map(run_trials, [t for ts in tasks for t in ts], stream, header, progress)
        results, at = [], 0
        for (_, _, name), ts in zip(names, tasks, strict=True):
            results.append(merge_trials(on_grid, name, flat[at:at + len(ts)]))
            at += len(ts)
    return [_cell(obj, ptr, res.onset, res.landing, grid.condition(name).scoring.tolerance)
            for (obj, ptr, name), res in zip(names, results, strict=True)]


def to_json(cells: list[Cell]) -> list[dict[str, Any]]:
    return [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(c).items()}
            for c in cells]


def _label(v: float | None) -> str:
    return "none" if v is None else f"{v:+.3f}"


def format_grid(cells: list[Cell], objects: list[float | None], pointings: list[float | None]) -> str:
    """Two tables, objects down, pointed places across: onset medians, and where the saccades went."""
    by = {(c.object, c.pointing): c for c in cells}

    def onset(c: Cell) -> str:
        return "-" if not c.saccades else f"{c.onset_median:.0f} [{c.onset_ci95[0]:.0f}-{c.onset_ci95[1]:.0f}]"

    def went(c: Cell) -> str:
        return f"{100 * c.to_object:.0f}/{100 * c.to_pointing:.0f}/{100 * (c.elsewhere + c.no_saccade):.0f}"

    head = f"{CORNER:>18} " + " ".join(f"{_label(p):>16}" for p in pointings)
    rows: list[str] = []
    for title, show in (("first-saccade onset, median step [95% CI] (no saccade in any trial: -)", onset),
                        ("where the first saccade went, % of trials: to the object / to the pointed place / "
                         "elsewhere or none", went)):
        rows += ["", title, head] if rows else [title, head]
        rows += [f"{_label(o):>18} " + " ".join(f"{show(by[o, p]):>16}" for p in pointings) for o in objects]
    return "\n".join(rows)


def plot_grid(cells: list[Cell], objects: list[float | None], pointings: list[float | None], path: str | Path,
              title: str = "") -> Path:
    """Two heat maps: the onset median and the share of trials whose first saccade went to the object."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = {(c.object, c.pointing): c for c in cells}
    onset = np.array([[by[o, p].onset_median for p in pointings] for o in objects])
    share = np.array([[100 * by[o, p].to_object for p in pointings] for o in objects])
    fig, axes = plt.subplots(1, 2, figsize=(4 + 1.6 * len(pointings), 1.5 + 0.8 * len(objects)))
    for ax, values, name, cmap, limits in ((axes[0], onset, "onset median (steps)", "magma", None),
                                           (axes[1], share, "first saccade to the object (%)", "viridis", (0, 100))):
        shown = np.nan_to_num(values, nan=0.0)
        lo, hi = limits or (float(shown.min()), float(shown.max()) or 1.0)
        im = ax.imshow(shown, cmap=cmap, aspect="auto", vmin=lo, vmax=hi)
        for (i, j), v in np.ndenumerate(values):  # both maps run dark to light: dark cells get white digits
            light = math.isfinite(v) and (v - lo) > 0.5 * (hi - lo)
            ax.text(j, i, f"{v:.0f}" if math.isfinite(v) else "-", ha="center", va="center", fontsize=8,
                    color="black" if light else "white")
        ax.set_xticks(range(len(pointings)), [_label(p) for p in pointings], fontsize=7)
        ax.set_yticks(range(len(objects)), [_label(o) for o in objects], fontsize=7)
        ax.set_xlabel("pointed place (rad)")
        ax.set_ylabel("object (rad)")
        ax.set_title(name, fontsize=9)
        fig.colorbar(im, ax=ax, pad=0.02)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
