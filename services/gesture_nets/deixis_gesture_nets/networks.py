"""The paper's two networks in torch, with PyBrain's `buildNetwork` semantics.

Why these shapes: the edge channels carry orientation modulo 180 deg, so the pointing *sign* must come from the
spatial layout across receptive fields, a nonlinear read-out: hence 196-49-8 with a sigmoid hidden layer. The
flow channels are already signed, so the flow network is linear, 392-8 (a least-squares map plus bias).

PyBrain semantics: linear input, sigmoid hidden layer, linear output, a bias into every non-input layer, and
with two layers the input is wired straight to the output. One deliberate deviation: PyBrain draws every weight
from N(0, 1), which saturates 49 sigmoids fed by 196 inputs; we use Xavier-uniform weights and zero biases,
drawn from a seeded generator so the same seed gives the same network.

Beside the paper's edge net, a stronger one (`arch="grid"`, not the paper's): the 196 values laid back on their
7x7 grid of receptive fields x 4 orientations, two 3x3 convolutions (the same local detector of "a finger here,
pointing that way" at every receptive field, so a hand held a field off the centre is read by the weights its
neighbour taught), then a hidden layer and the same 8 linear outputs, so the read-out, the strength and the
"no gesture" threshold work as for the paper's net. The paper's net stays the reference.

A grid net can also be a mean of several (`members` > 1): that many grid nets trained alike from seeds
seed, seed + 1, ..., whose 8-codes are averaged before the read-out. Why: each net trained on the same actors
errs on new actors in its own way (one net's hold median on unseen actors is ~6°, the mean of two nets' codes
~5.4°: docs/results/gesture-limits.md), and averaging the members' codes cancels the part of the error that
is each one's own (an ensemble, the classical variance reduction), while the read-out, strength and threshold
stay those of one net.

And a grid net can read each frame twice (`mirror_mean`): as it is, and in a mirror (x -> -x: columns of
receptive fields reversed, orientations 45 <-> 135 deg), the mirror's 8-code mirrored back (direction k ->
4 - k), the two codes averaged. Why: the task is symmetric under that mirror (a mirrored gesture is a valid
gesture, by a left-handed actor: the nets are trained on both), but a trained net is only nearly symmetric;
averaging over the symmetry makes its read-out exactly mirror-equivariant and cancels the part of its error
that is not (measured: a single net's hold median on validation actors 5.98° -> 5.36°,
docs/results/gesture-limits.md). The weights are those of the net trained without it.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from deixis_proto import EDGE_FEATURES, EDGE_ORIENTATIONS_DEG, FEATURE_GRID, FLOW_FEATURES

from .tuning import DIRECTIONS

EDGE_INPUTS = EDGE_FEATURES  # the contract's sizes (proto): 7 x 7 receptive fields x 4 or 8
EDGE_HIDDEN = 49
FLOW_INPUTS = FLOW_FEATURES
ARCHS = ("paper", "grid")  # the paper's 196-49-8 / 392-8, and the convolutional edge net beside it
GRID_CHANNELS = 16  # the grid net's default channels per convolution
GRID_HIDDEN = 64  # and its default hidden units after them


@dataclass(frozen=True)
class NetSpec:
    """What to build: `kind` is "edge" (196-49-8) or "flow" (392-8); `arch` "paper" (those) or "grid" (the
    convolutional edge net, `hidden` units after its convolutions)."""

    kind: str
    inputs: int
    hidden: int
    outputs: int = DIRECTIONS
    arch: str = "paper"
    channels: int = 0  # the grid arch's channels per convolution (0 for the paper's nets)
    members: int = 1  # grid arch: nets whose 8-codes are averaged (1: a single net)
    mirror_mean: bool = False  # grid arch: also read the mirrored frame and average (mirror-equivariant read-out)

    def __post_init__(self) -> None:
        if self.arch not in ARCHS:
            raise ValueError(f"network arch must be one of {ARCHS}, got {self.arch!r}")
        if self.members < 1 or (self.members > 1 and self.arch != "grid"):
            raise ValueError("members >= 1 is required, and a mean of several nets is a grid arch's option only")
        if self.mirror_mean and self.arch != "grid":
            raise ValueError("mirror_mean is a grid arch's option only")
        if self.arch == "grid" and (self.kind != "edge" or self.inputs != EDGE_INPUTS or self.hidden < 1
                                    or self.channels < 1):
            raise ValueError("the grid arch is an edge net (196 inputs) with channels and a hidden layer")

    @staticmethod
    def of(kind: str, arch: str = "paper", channels: int = GRID_CHANNELS, hidden: int = GRID_HIDDEN) -> NetSpec:
        if kind == "edge" and arch == "grid":
            return NetSpec("edge", EDGE_INPUTS, hidden, arch=arch, channels=channels)
        if kind == "edge":
            return NetSpec("edge", EDGE_INPUTS, EDGE_HIDDEN, arch=arch)
        if kind == "flow":
            return NetSpec("flow", FLOW_INPUTS, 0, arch=arch)
        raise ValueError(f"network kind must be 'edge' or 'flow', got {kind!r}")


MIRROR_CODE = [(DIRECTIONS // 2 - k) % DIRECTIONS for k in range(DIRECTIONS)]  # direction k -> 4 - k
MIRROR_ORIENTATIONS = [0, 3, 2, 1]  # 0, 45, 90, 135 deg -> 0, 135, 90, 45


def mirror_edges(x: torch.Tensor) -> torch.Tensor:
    """(N, 196) edge features as a mirror (x -> -x) shows them: columns c <-> 6 - c, 45 <-> 135 deg (as
    deixis_gesture_lab's Frames.mirrored lays them)."""
    g = FEATURE_GRID
    grid = x.reshape(x.shape[0], g, g, -1).flip(2)
    return grid[..., MIRROR_ORIENTATIONS].reshape(x.shape[0], -1)


class _Grid(nn.Module):
    """(N, 196) RF-major edge features -> (N, 4, 7, 7): index (r * 7 + c) * 4 + o, as deixis_features lays them."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        g = FEATURE_GRID
        return x.reshape(x.shape[0], g, g, -1).permute(0, 3, 1, 2)


class PointingNet(nn.Module):
    """A feed-forward net in PyBrain's default form: [Linear -> Sigmoid ->] Linear, every layer biased; or, with
    `spec.arch == "grid"`, the convolutional edge net (ReLU units, the same 8 linear outputs)."""

    def __init__(self, spec: NetSpec, seed: int = 0) -> None:
        super().__init__()
        self.spec = spec
        if spec.members > 1:
            one = NetSpec(**{**asdict(spec), "members": 1, "mirror_mean": False})
            self.members = nn.ModuleList(PointingNet(one, seed=seed + k) for k in range(spec.members))
            return
        if spec.arch == "grid":
            c, o = spec.channels, len(EDGE_ORIENTATIONS_DEG)
            self.layers = nn.Sequential(
                _Grid(), nn.Conv2d(o, c, 3, padding=1), nn.ReLU(), nn.Conv2d(c, c, 3, padding=1), nn.ReLU(),
                nn.Flatten(), nn.Linear(c * FEATURE_GRID**2, spec.hidden), nn.ReLU(),
                nn.Linear(spec.hidden, spec.outputs))
        elif spec.hidden > 0:
            self.layers = nn.Sequential(
                nn.Linear(spec.inputs, spec.hidden), nn.Sigmoid(), nn.Linear(spec.hidden, spec.outputs)
            )
        else:
            self.layers = nn.Sequential(nn.Linear(spec.inputs, spec.outputs))
        gen = torch.Generator().manual_seed(seed)
        for layer in self.layers:
            if isinstance(layer, nn.Conv2d):
                fan_in, fan_out = (layer.in_channels * 9, layer.out_channels * 9)
                bound = (6.0 / (fan_in + fan_out)) ** 0.5
                with torch.no_grad():
                    layer.weight.copy_(torch.rand(layer.weight.shape, generator=gen) * 2 * bound - bound)
                    if layer.bias is not None:
                        layer.bias.zero_()
            elif isinstance(layer, nn.Linear):
                bound = (6.0 / (layer.in_features + layer.out_features)) ** 0.5
                with torch.no_grad():
                    layer.weight.copy_(torch.rand(layer.weight.shape, generator=gen) * 2 * bound - bound)
                    layer.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] != self.spec.inputs:
            raise ValueError(f"{self.spec.kind} net takes {self.spec.inputs} inputs, got {x.shape[-1]}")
        if not self.spec.mirror_mean:
            return self._read(x)
        both = self._read(torch.cat([x, mirror_edges(x)]))  # one pass over the frames and their mirrors
        return 0.5 * (both[: len(x)] + both[len(x):, MIRROR_CODE])

    def _read(self, x: torch.Tensor) -> torch.Tensor:
        if self.spec.members > 1:
            return torch.stack([m(x) for m in self.members]).mean(dim=0)
        return self.layers(x)

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())


def build(kind: str, seed: int = 0, arch: str = "paper", channels: int = GRID_CHANNELS,
          hidden: int = GRID_HIDDEN) -> PointingNet:
    """The edge-NN (196-49-8) or the flow-NN (392-8), or the grid edge net (`arch="grid"`: `channels` per
    convolution, `hidden` units after them), initialised from `seed`."""
    return PointingNet(NetSpec.of(kind, arch, channels, hidden), seed=seed)


def mean_of(nets: list[PointingNet], mirror_mean: bool = False) -> PointingNet:
    """One net that averages the 8-codes of `nets` (single grid nets of one spec): their weights, copied; with
    `mirror_mean`, each frame read as it is and mirrored (see the module's docstring)."""
    specs = {n.spec for n in nets}
    if len(specs) != 1 or len(nets) < (1 if mirror_mean else 2):
        raise ValueError("mean_of needs two or more nets of one spec (or one, read mirrored too)")
    one = specs.pop()
    if one.arch != "grid" or one.members != 1 or one.mirror_mean:
        raise ValueError("mean_of averages single grid nets")
    mean = PointingNet(NetSpec(**{**asdict(one), "members": len(nets), "mirror_mean": mirror_mean}))
    if len(nets) == 1:
        mean.load_state_dict(nets[0].state_dict())
    else:
        for member, net in zip(mean.members, nets, strict=True):
            member.load_state_dict(net.state_dict())
    return mean.eval()


def save(net: PointingNet, path: Path, meta: dict[str, Any] | None = None) -> None:
    """Write the weights (`<path>`, a torch state dict) and a JSON sidecar with the spec and `meta`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(net.state_dict(), path)
    sidecar = {"spec": asdict(net.spec), **(meta or {})}
    path.with_suffix(".json").write_text(json.dumps(sidecar, indent=2, sort_keys=True) + "\n")


def load(path: Path) -> tuple[PointingNet, dict[str, Any]]:
    """Read weights written by `save`; the sidecar's spec decides the shape. Raises a clear error otherwise."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no weights at {path}")
    sidecar_path = path.with_suffix(".json")
    if not sidecar_path.is_file():
        raise FileNotFoundError(f"weights {path} lack their sidecar {sidecar_path}")
    meta = json.loads(sidecar_path.read_text())
    spec = NetSpec(**meta["spec"])
    net = PointingNet(spec)
    state = torch.load(path, map_location="cpu", weights_only=True)
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise ValueError(f"weights {path} do not fit a {spec.kind} net {spec}: {exc}") from exc
    net.eval()
    return net, meta
