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

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .engine import Engine
from .protocol import ProtocolSpec
from .spec import ModelSpec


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
    eng = Engine(model, [seed], [trial], protocols.saccade(), protocols.first_saccade)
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


def plot_history(hist: TrialHistory, path: str | Path, title: str = "") -> Path:
    """draw_history, written to `path` (PNG)."""
    import matplotlib.pyplot as plt

    fig = draw_history(hist, title)
    path = Path(path)
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path
