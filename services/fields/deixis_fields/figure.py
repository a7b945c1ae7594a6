"""The paper's Figure 2 for one trial: each field's activation over space × time, where its output passes 0.5.

Only matplotlib (Agg) and the pure engine are used; the live viewer is a separate program. In the saccade
motor field one attractor is outlined, as in the paper: the one the marked saccade onset belongs to, the
connected region above threshold present at the onset step (or the latest one before it; without an onset, the
first to form), so the onset line and the outline are the same event: the outline begins where u_s first
crosses threshold for that saccade and the dashed line, drawn across every panel, is the reset node's onset
that commands it (later saccades' attractors would hide which one the onset belongs to). The legend names
both, and the red outlines of the other fields (output above 0.5). Axes carry units: the space's (image angle
in rad for the pipeline, the model file's `space.unit` otherwise) across, model step (1 step = 1 ms) down; the
caller's title says which trial is shown and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .builder import build
from .simulator import Simulator
from .spec import ModelSpec, ProtocolSpec


@dataclass
class TrialHistory:
    """Activations of one trial: fields (steps × samples), nodes (steps), the saccade onset (−1: none)."""

    steps: np.ndarray
    fields: dict[str, np.ndarray]
    nodes: dict[str, np.ndarray]
    coords: np.ndarray
    onset: int
    offset: int
    landing: float
    space_label: str = "image angle (rad)"  # the x axis: the space and its unit


def record_trial(model: ModelSpec, protocols: ProtocolSpec, name: str, seed: int, trial: int = 0,
                 extra_steps: int = 100) -> TrialHistory:
    """Run one trial of `name` step by step, keeping every activation, until `extra_steps` past the offset."""
    cond = protocols.condition(name)
    eng = Simulator(build(model, saccade=protocols.saccade()), [seed], [trial], protocols.first_saccade)
    changes = set(cond.change_steps())
    rows: list[np.ndarray] = []
    stop_at = cond.t_max
    for t in range(1, cond.t_max + 1):
        if t in changes:
            eng.set_stimuli(cond.active(t))
        eng.step(1)
        rows.append(eng.u[0].copy())
        if eng.offset[0] >= 0 and stop_at == cond.t_max:
            stop_at = min(cond.t_max, t + extra_steps)
        if t >= stop_at:
            break
    u = np.array(rows)
    fields = {k: u[:, eng.slices[k]] for k in eng.fields}
    nodes = {k: u[:, eng.slices[k].start] for k in eng.nodes}
    return TrialHistory(np.arange(1, len(rows) + 1), fields, nodes, eng.coords, int(eng.onset[0]),
                        int(eng.offset[0]), float(eng.landing[0]))


def first_region(above: np.ndarray) -> np.ndarray:
    """The 8-connected region of a (steps × samples) boolean map that contains its earliest True cell(s)."""
    start = np.zeros_like(above, dtype=bool)
    rows = np.flatnonzero(above.any(axis=1))
    if rows.size == 0:
        return start
    start[rows[0]] = above[rows[0]]
    return _grow(above, start)


def onset_region(above: np.ndarray, steps: np.ndarray, onset: int) -> np.ndarray:
    """The 8-connected region of a (steps × samples) boolean map that the saccade at `onset` belongs to: the one
    above threshold at the onset's row, else the latest one before it; without an onset, the first region."""
    if onset <= 0 or not above.any():
        return first_region(above)
    row = min(int(np.searchsorted(steps, onset)), len(steps) - 1)
    rows = np.flatnonzero(above[: row + 1].any(axis=1))
    if rows.size == 0:  # nothing above threshold before the onset (too coarse snapshots): the first region
        return first_region(above)
    start = np.zeros_like(above, dtype=bool)
    start[rows[-1]] = above[rows[-1]]
    return _grow(above, start)


def _grow(above: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """`seeds` grown to every cell of `above` 8-connected to them."""
    keep = seeds.copy()
    stack = [(int(r), int(c)) for r, c in zip(*np.nonzero(seeds), strict=True)]
    n_r, n_c = above.shape
    while stack:
        r, c = stack.pop()
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < n_r and 0 <= cc < n_c and above[rr, cc] and not keep[rr, cc]:
                    keep[rr, cc] = True
                    stack.append((rr, cc))
    return keep


def draw_history(hist: TrialHistory, title: str = "") -> Any:
    """The figure (a matplotlib Figure): one panel per field (space × time, activation in colour, output > 0.5
    outlined in red; in s the saccade's attractor), the saccade onset dashed across every panel, the nodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    names = list(hist.fields)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(7, 2.3 * (len(names) + 1)), sharex=False)
    extent = (hist.coords[0], hist.coords[-1], hist.steps[-1], hist.steps[0])
    onset_label = f"saccade onset, step {hist.onset} (reset node)"
    for ax, name in zip(axes, names, strict=False):
        u = hist.fields[name]
        im = ax.imshow(u, aspect="auto", extent=extent, cmap="viridis", vmin=-10, vmax=10, interpolation="nearest")
        above = u > 0  # σ(β·u) > 0.5  ⇔  u > 0, for every β
        handles = []
        if name == "s":
            above = onset_region(above, hist.steps, hist.onset)
            rows = np.flatnonzero(above.any(axis=1))
            what = (f"the saccade's attractor: u_s > 0 from step {int(hist.steps[rows[0]])}" if rows.size
                    else "the saccade's attractor: u_s > 0 (none)")
        else:
            what = f"output > 0.5 (u_{name} > 0)"
        if above.any() and len(hist.steps) > 1:
            ax.contour(hist.coords, hist.steps, above.astype(float), levels=[0.5], colors="red", linewidths=0.8)
        handles.append(Line2D([], [], color="red", lw=0.8, label=what))
        if hist.onset > 0:
            ax.axhline(hist.onset, color="white", ls="--", lw=0.8)
            handles.append(Line2D([], [], color="white", ls="--", lw=0.8, label=onset_label))
        leg = ax.legend(handles=handles, fontsize=6.5, loc="lower right", framealpha=0.6)
        leg.get_frame().set_facecolor("0.3")
        for text in leg.get_texts():
            text.set_color("white")
        ax.set_ylabel(f"{name}: model step\n(1 step = 1 ms)")
        ax.set_xlabel(hist.space_label)
        fig.colorbar(im, ax=ax, pad=0.01, label=f"activation u_{name} (a.u.)")
    for name, trace in hist.nodes.items():
        axes[-1].plot(hist.steps, trace, label=name)
    if hist.onset > 0:
        axes[-1].axvline(hist.onset, color="red", ls="--", lw=0.8, label=onset_label)
    axes[-1].set_xlabel("model step (1 step = 1 ms)")
    axes[-1].set_ylabel("node activation (a.u.)")
    axes[-1].legend(fontsize=7, ncol=3)
    fig.suptitle(title or f"saccade onset {hist.onset}, landing {hist.landing:.3f}", fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig: Any, path: str | Path) -> Path:
    """A figure written to `path` (PNG, 110 dpi) and closed, written or not: every field plot's last step."""
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path


def plot_history(hist: TrialHistory, path: str | Path, title: str = "") -> Path:
    """draw_history, written to `path` (PNG)."""
    return save_figure(draw_history(hist, title), path)


# ---------------------------------------------------------------------------------------------- 2-D models
@dataclass
class RetinaHistory:
    """One trial of a 2-D model: every field as an image (elevation × azimuth) at chosen steps, the nodes at
    every step, the stimuli on at each chosen step, and the first saccade (onset, offset, 2-D target)."""

    snapshot_steps: list[int]
    snapshots: list[dict[str, np.ndarray]]
    stimuli: list[list[Any]]
    steps: np.ndarray
    nodes: dict[str, np.ndarray]
    xs: np.ndarray
    ys: np.ndarray
    onset: int
    offset: int
    target: tuple[float, float]
    fovea_deg: float
    targets_of: dict[str, str]  # input name -> the element it drives
    unit: str = "deg"


def parse_plot_steps(text: str | None) -> list[int | str]:
    """`--plot-steps`: comma-separated model steps and the words `onset` and `offset` (the first saccade's), in
    any order; ValueError naming the bad item. None or empty: the default (100, 300, onset, offset)."""
    if not text:
        return [100, 300, "onset", "offset"]
    out: list[int | str] = []
    for item in (i.strip() for i in text.split(",") if i.strip()):
        if item in ("onset", "offset"):
            out.append(item)
            continue
        try:
            step = int(item)
        except ValueError:
            raise ValueError(f"--plot-steps: {item!r} is neither a step number nor onset/offset") from None
        if step < 1:
            raise ValueError(f"--plot-steps: steps start at 1, got {step}")
        out.append(step)
    return out


def record_retina_trial(model: ModelSpec, protocols: ProtocolSpec, name: str, seed: int, trial: int = 0,
                        at: list[int | str] | None = None) -> RetinaHistory:
    """Run one trial of a 2-D model step by step and keep its fields at the steps `at` (parse_plot_steps). The
    `onset` snapshot is the state the saccade's target was read from (the fields as the step that fired the
    reset node found them); a step past the trial's end is dropped."""
    from .spec.model import FovealCoupling
    from .trial import make_engine

    at = at if at is not None else parse_plot_steps(None)
    cond = protocols.condition(name)
    eng: Any = make_engine(model, [seed], [trial], protocols.saccade(), protocols.first_saccade)
    changes = set(cond.change_steps())
    kept: dict[int, dict[str, np.ndarray]] = {}
    on_at: dict[int, list[Any]] = {}
    wanted = {s for s in at if isinstance(s, int)}
    onset, offset, target = -1, -1, (math.nan, math.nan)
    nodes: list[list[float]] = []
    last = 0
    for t in range(1, cond.t_max + 1):
        if t in changes:
            eng.set_stimuli(cond.active(t))
        before = eng.activations() if onset < 0 else {}  # what step t's detector reads (the target's state)
        events = eng.step(1)
        last = t
        nodes.append([float(eng.V[0, i]) for i in range(len(eng.nodes))])
        for e in events:
            if e.offset is None and onset < 0:
                onset, target = e.onset, (float(e.landing), float(getattr(e, "landing_y", 0.0)))
                kept[t], on_at[t] = before, list(eng.stimuli)
            elif e.offset is not None and offset < 0:
                offset = int(e.offset)
                kept.setdefault(t, eng.activations())
                on_at.setdefault(t, list(eng.stimuli))
        if t in wanted and t not in kept:  # a chosen step: the fields once it has been integrated
            kept[t], on_at[t] = eng.activations(), list(eng.stimuli)
        if bool(eng.done[0]):  # the first saccade is over and the protocol stops there: nothing changes after
            break
    named = {"onset": onset, "offset": offset}
    chosen = sorted({s if isinstance(s, int) else named[s] for s in at} - {-1})
    chosen = [s for s in chosen if s in kept and s <= last]
    fovea = [c.sigma for c in eng.model.couplings if isinstance(c, FovealCoupling)]
    return RetinaHistory(chosen, [kept[s] for s in chosen], [on_at[s] for s in chosen],
                         np.arange(1, last + 1), {k: np.array(nodes)[:, i] for i, k in enumerate(eng.nodes)},
                         eng.grid.xs, eng.grid.ys, onset, offset, target,
                         (fovea[0] if fovea else 0.0) * eng.grid.step,
                         {k: c.target for k, c in eng.inputs_spec.items()},
                         str(model.data.get("space", {}).get("unit", "deg")))


def draw_retina(hist: RetinaHistory, title: str = "") -> Any:
    """A 2-D model's trial as a matplotlib Figure: a row per chosen step, a column per field, each field's
    activation as an image over azimuth × elevation (output > 0.5 outlined in red), the inputs driving that
    field (an object's place as a white ring, a pointing ray as a white line from the hand), the fovea as a
    dashed circle, and the first saccade's target as a red cross on every image; below, the nodes over time
    with the chosen steps and the onset marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    names = [k for k in (hist.snapshots[0] if hist.snapshots else {}) if np.ndim(hist.snapshots[0][k]) == 2]
    rows, cols = max(1, len(hist.snapshots)), max(1, len(names))
    fig = plt.figure(figsize=(2.6 * cols + 1.0, 2.1 * rows + 2.6), layout="constrained")
    grid = fig.add_gridspec(rows + 1, cols, height_ratios=[1.0] * rows + [1.2])
    images = []
    extent = (hist.xs[0], hist.xs[-1], hist.ys[0], hist.ys[-1])
    u = hist.unit
    im = None
    for i, (step, snap, stimuli) in enumerate(zip(hist.snapshot_steps, hist.snapshots, hist.stimuli, strict=True)):
        when = (f"onset, step {step}" if step == hist.onset else
                f"offset, step {step}" if step == hist.offset else f"step {step}")
        for j, name in enumerate(names):
            ax = fig.add_subplot(grid[i, j])
            images.append(ax)
            a = snap[name]
            im = ax.imshow(a, origin="lower", extent=extent, cmap="viridis", vmin=-10, vmax=10,
                           interpolation="nearest")
            if (a > 0).any() and (a <= 0).any():
                ax.contour(hist.xs, hist.ys, (a > 0).astype(float), levels=[0.5], colors="red", linewidths=0.8)
            for s in stimuli:
                if hist.targets_of.get(s.input) != name or s.input in ("fixation_drive", "gaze_drive"):
                    continue
                if s.direction and s.input in ("edge", "flow"):
                    reach = float(np.hypot(extent[1] - extent[0], extent[3] - extent[2]))
                    ax.plot([s.position, s.position + reach * math.cos(s.direction)],
                            [s.y, s.y + reach * math.sin(s.direction)], color="white", lw=0.7, ls=":")
                else:
                    ax.plot([s.position], [s.y], marker="o", mfc="none", mec="white", ms=13, mew=1.0)
            if hist.fovea_deg > 0:
                ax.add_patch(Circle((0.0, 0.0), hist.fovea_deg, fill=False, ec="white", ls="--", lw=0.6))
            if hist.onset > 0:
                ax.plot([hist.target[0]], [hist.target[1]], marker="x", color="red", ms=8, mew=1.5)
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
            ax.set_title(f"{name}, {when}", fontsize=7.5)
            ax.tick_params(labelsize=6)
            if i == rows - 1:
                ax.set_xlabel(f"azimuth ({u})", fontsize=7)
            if j == 0:
                ax.set_ylabel(f"elevation ({u})", fontsize=7)
    if im is not None:
        fig.colorbar(im, ax=images, shrink=0.7, pad=0.01, label="activation u (a.u.)")
    ax = fig.add_subplot(grid[rows, :])
    for name, trace in hist.nodes.items():
        ax.plot(hist.steps, trace, label=f"node {name}", lw=0.9)
    for step in hist.snapshot_steps:
        ax.axvline(step, color="0.6", lw=0.6, ls=":")
    if hist.onset > 0:
        ax.axvline(hist.onset, color="red", ls="--", lw=0.8)
    ax.set_xlabel("model step (1 step = 1 ms); dotted: the steps shown above, dashed red: the saccade's onset "
                  "(its images: the fields the target was read from)", fontsize=7.5)
    ax.set_ylabel("node activation (a.u.)")
    handles = [Line2D([], [], color="red", lw=0.8, label="output > 0.5 (u > 0)"),
               Line2D([], [], color="red", marker="x", ls="none", label="the first saccade's target"),
               Line2D([], [], color="white", marker="o", mfc="none", ls="none", mec="k", label="an object's input"),
               Line2D([], [], color="k", ls=":", lw=0.7, label="a pointing ray (from the hand)"),
               Line2D([], [], color="k", ls="--", lw=0.6, label=f"the fovea (p -> x, 1 sigma: {hist.fovea_deg:g} {u})")]
    ax.legend(handles=[*ax.get_legend_handles_labels()[0], *handles], fontsize=6.5, ncol=4, loc="upper left")
    tgt = (f"target ({hist.target[0]:.1f}, {hist.target[1]:.1f}) {u}" if hist.onset > 0 else "no saccade")
    fig.suptitle(title or f"saccade onset {hist.onset}, {tgt}", fontsize=9)
    return fig


def plot_retina(hist: RetinaHistory, path: str | Path, title: str = "") -> Path:
    """draw_retina, written to `path` (PNG)."""
    return save_figure(draw_retina(hist, title), path)
