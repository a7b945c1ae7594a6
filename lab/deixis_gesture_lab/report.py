"""Turns cross-validation figures into the target checks (accuracy against the fingertip baseline, silence
where nobody points) and a readable table.

Why fold means: each fold is one draw of unseen actors; the mean over folds is the expected figure on a new
actor and the worst fold says how much it varies. Targets are checked on the held-out actors, the set the
issue names; the angle band and the lighting/background family are reported beside them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .metrics import improvement_pct

NEGATIVE_KINDS = ("nobody", "rest", "poised", "saccade", "ball")  # Frames.negative_kinds, in the targets' order
HIGHER_IS_BETTER = ("octant_pct", "side_pct", "hold_said_gesture_pct", "transport_said_gesture_pct")
# (label, path into a held-out set's figures, comparison, bound)
TARGETS = (
    ("edge hold median <= 12 deg", ("edge", "hold", "median_deg"), "<=", 12.0),
    ("edge hold mean <= 18 deg", ("edge", "hold", "mean_deg"), "<=", 18.0),
    ("edge hold octant >= 75 %", ("edge", "hold", "octant_pct"), ">=", 75.0),
    ("flow transport median <= 25 deg", ("flow", "transport", "median_deg"), "<=", 25.0),
    ("flow moving mean <= 25 deg", ("flow", "moving", "mean_deg"), "<=", 25.0),
    ("flow rest/moving strength < 0.25", ("flow", "rest_over_moving_strength"), "<", 0.25),
    *((f"false gesture, {kind} <= 5 %", ("false_gesture", kind, "said_pct"), "<=", 5.0) for kind in NEGATIVE_KINDS),
)
ROWS = (
    ("edge", "hold"), ("edge", "hold_said"), ("edge", "transport"), ("edge", "transport_late"),
    ("flow", "transport"), ("flow", "moving"), ("flow", "hold"),
    ("fingertip", "hold"), ("fingertip", "transport"), ("fingertip", "moving"),
    ("shuffled", "edge_hold"), ("shuffled", "flow_moving"),
)
COLUMNS = ("median_deg", "mean_deg", "octant_pct", "side_pct", "frames")


def _get(d: dict[str, Any], path: tuple[str, ...]) -> float:
    for key in path:
        if not isinstance(d, dict) or key not in d:
            return float("nan")
        d = d[key]
    return float(d) if isinstance(d, int | float) else float("nan")


def fold_mean(result: dict[str, Any], set_name: str, path: tuple[str, ...]) -> tuple[float, float]:
    """(mean over folds, worst fold) of one figure of one held-out set; worst = max for errors and false
    gestures, min for the shares that should be high."""
    values = [_get(f.get(set_name, {}), path) for f in result["folds"]]
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return float("nan"), float("nan")
    worst = min(values) if path[-1] in HIGHER_IS_BETTER else max(values)
    return float(np.mean(values)), float(worst)


def check_targets(result: dict[str, Any], set_name: str = "actors") -> list[dict[str, Any]]:
    """Each target with its fold-mean value and whether it is met; plus the two baseline comparisons."""
    out = []
    for label, path, op, bound in TARGETS:
        value, worst = fold_mean(result, set_name, path)
        ok = {"<=": value <= bound, ">=": value >= bound, "<": value < bound}[op]
        out.append({"target": label, "value": value, "worst_fold": worst, "met": bool(ok)})
    for label, model, base in (
        ("edge hold mean >= 30 % below fingertip", ("edge", "hold", "mean_deg"), ("fingertip", "hold", "mean_deg")),
        ("flow moving mean >= 30 % below fingertip", ("flow", "moving", "mean_deg"),
         ("fingertip", "moving", "mean_deg")),
    ):
        m, _ = fold_mean(result, set_name, model)
        b, _ = fold_mean(result, set_name, base)
        gain = improvement_pct(m, b)
        out.append({"target": label, "value": gain, "worst_fold": float("nan"), "met": bool(gain >= 30.0)})
    return out


def false_gesture_line(result: dict[str, Any], set_name: str, worst_fold: bool = True) -> str:
    """'false gesture: nobody 1.2 % [2.0] (3000 frames), ...': fold mean, worst fold, frames per fold."""
    parts = []
    for kind in NEGATIVE_KINDS:
        mean, worst = fold_mean(result, set_name, ("false_gesture", kind, "said_pct"))
        frames, _ = fold_mean(result, set_name, ("false_gesture", kind, "frames"))
        if math.isfinite(mean):
            bracket = f" [{worst:.1f}]" if worst_fold else ""
            parts.append(f"{kind} {mean:.1f} %{bracket} ({frames:.0f} frames)")
    return "false gesture (said on frames where nobody points): " + (", ".join(parts) or "no negative frames")


def weights_table(scored: dict[str, Any]) -> str:
    """Fixed weights scored on a whole dataset (`evaluate --weights`): accuracy beside the false gestures."""
    result = {"folds": [{"all": scored}]}
    lines = [f"{'net':<10}{'phase':<16}" + "".join(f"{c:>12}" for c in COLUMNS)]
    for net, phase in (("edge", "hold"), ("edge", "hold_said"), ("flow", "transport"), ("flow", "moving")):
        vals = [fold_mean(result, "all", (net, phase, c))[0] for c in COLUMNS]
        lines.append(f"{net:<10}{phase:<16}" + "".join(f"{v:>12.1f}" for v in vals))
    lines.append(false_gesture_line(result, "all", worst_fold=False))
    return "\n".join(lines)


def table(result: dict[str, Any]) -> str:
    """Fold means of every row of every held-out set, then the target checks."""
    sets = [s for s in ("actors", "angle_band", "family") if any(s in f for f in result["folds"])]
    lines = []
    for s in sets:
        lines.append(f"== held out: {s} (mean over {len(result['folds'])} folds)")
        lines.append(f"{'net':<10}{'phase':<16}" + "".join(f"{c:>12}" for c in COLUMNS))
        for net, phase in ROWS:
            vals = [fold_mean(result, s, (net, phase, c))[0] for c in COLUMNS]
            if all(math.isnan(v) for v in vals):
                continue
            lines.append(f"{net:<10}{phase:<16}" + "".join(f"{v:>12.1f}" for v in vals))
        ratio = fold_mean(result, s, ("flow", "rest_over_moving_strength"))[0]
        lines.append(f"flow strength at rest / while moving: {ratio:.3f}")
        det = {k: fold_mean(result, s, ("detect", k))[0] for k in
               ("none_said_gesture_pct", "rest_said_gesture_pct", "hold_said_gesture_pct",
                "transport_said_gesture_pct")}
        lines.append("'gesture' said on: " + ", ".join(f"{k.split('_')[0]} {v:.0f} %" for k, v in det.items()))
        lines.append(false_gesture_line(result, s))
    lines.append("== targets (held-out actors, fold mean; worst fold in brackets)")
    for t in check_targets(result):
        mark = "MET " if t["met"] else "MISS"
        worst = "" if math.isnan(t["worst_fold"]) else f" [{t['worst_fold']:.2f}]"
        lines.append(f"  {mark} {t['target']:<44} {t['value']:.2f}{worst}")
    return "\n".join(lines)
