"""The paper's Figure 2 for one trial: each field's activation over space × time, where its output passes 0.5.

Only matplotlib (Agg) and the pure engine are used; the live viewer is a separate program. In the saccade
motor field only the first attractor is outlined, as in the paper: the connected region above threshold that
forms first (later saccades' attractors would hide which one the onset belongs to). Axes carry units: image
angle in rad across, model step (1 step = 1 ms) down; the caller's title says which trial is shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    keep = np.zeros_like(above, dtype=bool)
    rows = np.flatnonzero(above.any(axis=1))
    if rows.size == 0:
        return keep
    stack = [(int(rows[0]), int(c)) for c in np.flatnonzero(above[rows[0]])]
    for r, c in stack:
        keep[r, c] = True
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


def plot_history(hist: TrialHistory, path: str | Path, title: str = "") -> Path:
    """One panel per field (space × time, activation in colour, output > 0.5 outlined in red) + the nodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(hist.fields)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(7, 2.1 * (len(names) + 1)), sharex=False)
    extent = (hist.coords[0], hist.coords[-1], hist.steps[-1], hist.steps[0])
    for ax, name in zip(axes, names, strict=False):
        u = hist.fields[name]
        im = ax.imshow(u, aspect="auto", extent=extent, cmap="viridis", vmin=-10, vmax=10, interpolation="nearest")
        above = u > 0  # σ(β·u) > 0.5  ⇔  u > 0, for every β
        if name == "s":
            above = first_region(above)
        if above.any() and len(hist.steps) > 1:
            ax.contour(hist.coords, hist.steps, above.astype(float), levels=[0.5], colors="red", linewidths=0.8)
        ax.set_ylabel(f"{name}\nmodel step")
        ax.set_xlabel("image angle (rad)")
        fig.colorbar(im, ax=ax, pad=0.01, label="activation u")
    for name, trace in hist.nodes.items():
        axes[-1].plot(hist.steps, trace, label=name)
    if hist.onset > 0:
        axes[-1].axvline(hist.onset, color="red", ls="--", lw=0.8, label=f"onset {hist.onset}")
    axes[-1].set_xlabel("model step (1 step = 1 ms)")
    axes[-1].set_ylabel("node activation")
    axes[-1].legend(fontsize=7, ncol=4)
    fig.suptitle(title or f"saccade onset {hist.onset}, landing {hist.landing:.3f}", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
