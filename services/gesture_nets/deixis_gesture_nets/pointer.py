"""The service's and the experiment's one entry: two trained nets and the "is anybody pointing" test.

Why a strength threshold decides "no gesture": both nets are taught silence on frames where nobody points, so
the decoded vector's length (1 for a perfect target) is a graded cue strength; each threshold is the 99th
percentile of that net's strength on the training set's frames where nobody points (no person, the hand at
rest or poised before a reach, the eyes turned away by a saccade or onto the ball), shipped in `pointer.json`
(held out, 1-4 % of each kind of such frame then pass it: see the README). A frame whose edge strength
stays under its threshold while the flow strength stays under its own says "no gesture", so in the `object`
scenario the pointing field gets no input. The flow angle is reported only when the flow says something
(strength over its threshold): a still hand carries no flow direction.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .networks import EDGE_INPUTS, FLOW_INPUTS, PointingNet, load
from .tuning import decode, to_lower_half

WEIGHTS_DIR = Path(__file__).parent / "weights"
# Packaged weight sets by name: the paper's nets (the reference and the default), and `grid`: the grid edge net
# (networks.py; not the paper's architecture) beside the paper's flow net (docs/results/gesture-front-end.md);
# `grid6`: the mean of six 32-channel grid edge nets, each frame read mirrored too, beside the paper's flow net
# (docs/results/gesture-limits.md: the one set whose hold error on unseen actors is under 5 deg).
# A name that is not here is a folder.
PACKAGED = {"paper": WEIGHTS_DIR, "grid": Path(__file__).parent / "weights_grid",
            "grid6": Path(__file__).parent / "weights_grid6"}


def weights_folder(path: Path | str | None = None) -> Path:
    """The folder of a weight set: None or '' the shipped (paper) one, a PACKAGED name, or a folder path."""
    if path is None or str(path) == "":
        return WEIGHTS_DIR
    return PACKAGED.get(str(path), Path(path))
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Thresholds:
    """Strengths (1 = an ideal target) above which a net's output counts as a pointing cue."""

    edge_min_strength: float = 0.3
    flow_min_strength: float = 0.15


def predict(net: PointingNet, x: np.ndarray) -> np.ndarray:
    """(N, inputs) -> (N, 8) outputs, no gradient."""
    with torch.no_grad():
        return net(torch.as_tensor(np.asarray(x, dtype=np.float32))).numpy()


def calibrate(quiet_strength: np.ndarray, quantile: float = 0.99, floor: float = 0.05) -> float:
    """A threshold above `quantile` of the strengths seen where nobody points (no hand, rest)."""
    s = np.asarray(quiet_strength, dtype=np.float64)
    if len(s) == 0:
        raise ValueError("calibrate: no quiet frames")
    return float(max(floor, np.quantile(s, quantile)))


class Pointer:
    """Edge-NN + flow-NN read-out of one frame's features; pure (no bus, no torch outside `predict`)."""

    def __init__(self, edge_net: PointingNet, flow_net: PointingNet, thresholds: Thresholds,
                 meta: dict[str, Any] | None = None) -> None:
        if edge_net.spec.kind != "edge" or flow_net.spec.kind != "flow":
            raise ValueError("Pointer needs an edge net and a flow net")
        self.edge_net = edge_net
        self.flow_net = flow_net
        self.thresholds = thresholds
        self.meta = meta or {}

    @classmethod
    def load(cls, path: Path | str | None = None) -> Pointer:
        """Load `edge.pt`, `flow.pt` and `pointer.json` from `path`: a folder, or a PACKAGED name (None, '' and
        'paper' are the shipped paper's nets; 'grid' the grid edge net with the paper's flow net; 'grid6' the mean
        of six grid edge nets, read mirrored too, with the paper's flow net)."""
        folder = weights_folder(path)
        if not folder.is_dir():
            raise FileNotFoundError(f"weights folder {folder} does not exist")
        edge_net, _ = load(folder / "edge.pt")
        flow_net, _ = load(folder / "flow.pt")
        meta_path = folder / "pointer.json"
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        thresholds = Thresholds(**meta.get("thresholds", {}))
        drift = feature_drift(meta)
        if drift:
            log.warning("weights %s were trained on other feature settings than today's defaults: %s", folder, drift)
        return cls(edge_net, flow_net, thresholds, meta)

    def save(self, path: Path | str, meta: dict[str, Any]) -> None:
        """Write both nets and `pointer.json` (thresholds plus `meta`: config and metrics)."""
        from .networks import save

        folder = Path(path)
        save(self.edge_net, folder / "edge.pt")
        save(self.flow_net, folder / "flow.pt")
        body = {**meta, "thresholds": asdict(self.thresholds)}
        (folder / "pointer.json").write_text(json.dumps(body, indent=2, sort_keys=True) + "\n")

    def edge_readout(self, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,196) -> raw decoded (angle, strength) of the edge net."""
        return decode(predict(self.edge_net, _rows(edges, EDGE_INPUTS, "edges")))

    def flow_readout(self, flow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,392) -> raw decoded (angle, strength) of the flow net."""
        return decode(predict(self.flow_net, _rows(flow, FLOW_INPUTS, "flow")))

    def estimate(self, edges: np.ndarray, flow: np.ndarray | None) -> dict[str, Any]:
        """One frame: gesture flag, angles in ]-pi, 0[ (None where silent) and strengths.

        `flow` is None when the features stage had no valid flow for this frame (first frame, gap).
        """
        e_angle, e_strength = (float(a[0]) for a in self.edge_readout(np.asarray(edges)[None]))
        f_angle, f_strength = (None, 0.0)
        if flow is not None:
            fa, fs = self.flow_readout(np.asarray(flow)[None])
            f_angle, f_strength = float(fa[0]), float(fs[0])
        edge_on = e_strength >= self.thresholds.edge_min_strength
        flow_on = f_angle is not None and f_strength >= self.thresholds.flow_min_strength
        gesture = bool(edge_on or flow_on)
        return {
            "gesture": gesture,
            "edge_angle_rad": float(to_lower_half(e_angle)) if gesture and edge_on else None,
            "edge_strength": e_strength,
            "flow_angle_rad": float(to_lower_half(f_angle)) if gesture and flow_on and f_angle is not None else None,
            "flow_strength": f_strength,
        }


def feature_drift(meta: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    """{setting: (trained with, default now)} where the weights' feature settings differ from FeatureParams()."""
    from deixis_features.params import FeatureParams

    trained = meta.get("dataset", {}).get("feature_params", {})
    now = asdict(FeatureParams())
    return {k: (trained.get(k), v) for k, v in now.items() if k in trained and trained[k] != v}


def _rows(x: np.ndarray, width: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float32)
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name} must be (N, {width}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a
