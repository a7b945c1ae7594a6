"""How to train one network, apart from the training itself.

Why a module of its own: `deixis gestures train` turns every field into a flag, so the CLI reads this class
whenever any `deixis` command builds its parser; with the class beside the training loop that meant importing
torch (~3 s) for `deixis --help`.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class TrainConfig:
    """How to train one network. `schedule` is "early-stop" (default) or "paper" (online SGD, fixed epochs)."""

    schedule: str = field(default="early-stop", metadata={"help": "early-stop | paper"})
    lr: float = field(default=3e-3, metadata={"help": "learning rate (the paper: 0.05 with online SGD)"})
    epochs: int = field(default=1500, metadata={"help": "max epochs (paper: 10000)"})
    batch_size: int = field(default=64, metadata={"help": "the edge net's mini-batch size (paper schedule: 1)"})
    flow_batch_size: int = field(default=128, metadata={
        "help": "the flow net's mini-batch size (it reads ~3x the edge net's rows; paper schedule: 1)"})
    patience: int = field(default=30, metadata={"help": "epochs without validation gain before a drop or stop"})
    lr_drops: int = field(default=2, metadata={
        "help": "when patience runs out, go back to the best epoch and go on at lr * lr_drop, this many times"})
    lr_drop: float = field(default=0.3, metadata={"help": "learning-rate factor of each drop"})
    val_fraction: float = field(default=0.2, metadata={"help": "share of training gestures held for validation"})
    weight_decay: float = field(default=0.0, metadata={
        "help": "L2 penalty added to the gradient (PyBrain's default: 0; early stopping is the regulariser)"})
    full_motion_px: float = field(default=8.0, metadata={"help": "flow target reaches full length at this speed"})
    edge_from_frac: float = field(default=1.0, metadata={
        "help": "edge net skips this first share of a reach (1: hold frames only; the flow net reads the reach)"})
    edge_silent_poised: bool = field(default=True, metadata={
        "help": "the edge net learns silence on the raised hand before a reach too (Frames.poised)"})
    mirror: bool = field(default=True, metadata={"help": "add every frame's mirror image (x -> -x) to training"})
    edge_arch: str = field(default="paper", metadata={
        "help": "the edge net: paper (196-49-8) or grid (convolutions over the 7x7 fields, not the paper's)"})
    grid_channels: int = field(default=16, metadata={"help": "grid arch: channels per convolution"})
    grid_hidden: int = field(default=64, metadata={"help": "grid arch: hidden units after the convolutions"})
    grid_members: int = field(default=1, metadata={
        "help": "grid arch: edge nets trained from seeds seed, seed + 1, ... and shipped as one net that averages "
                "their 8-codes"})
    grid_mirror_mean: bool = field(default=False, metadata={
        "help": "grid arch: the trained edge net also reads each frame mirrored and averages the two codes "
                "(a mirror-equivariant read-out; the training is unchanged)"})
    angle_loss: float = field(default=0.0, metadata={
        "help": "grid arch: weight of a 1 - cos(angle error) loss beside the 8-code's (0: the code's alone)"})
    val_split: str = field(default="gesture", metadata={
        "help": "what the validation set holds out: gesture (of the training actors) or actor (whole actors)"})
    aug_gain_log_std: float = field(default=0.0, metadata={
        "help": "edge net: each training row scaled by exp(N(0, s)), the contrast of another light or skin"})
    aug_noise_std: float = field(default=0.0, metadata={
        "help": "edge net: N(0, s) added to every training feature (feature units, rectified at 0): camera noise"})
    aug_rf_dropout: float = field(default=0.0, metadata={
        "help": "edge net: each receptive field's 4 values zeroed with this probability (an occluded or missed edge)"})
    aug_shift: float = field(default=0.0, metadata={
        "help": "edge net: share of training rows moved one receptive field (24 px) in a random direction"})
    seed: int = 0

    def __post_init__(self) -> None:
        if self.schedule not in ("early-stop", "paper"):
            raise ValueError(f"schedule must be 'early-stop' or 'paper', got {self.schedule!r}")
        batches = min(self.batch_size, self.flow_batch_size)
        if self.lr <= 0 or self.epochs < 1 or batches < 1 or not 0 < self.val_fraction < 1:
            raise ValueError("lr > 0, epochs >= 1, batch sizes >= 1 and 0 < val_fraction < 1 are required")
        if self.lr_drops < 0 or not 0 < self.lr_drop < 1 or self.patience < 1:
            raise ValueError("lr_drops >= 0, 0 < lr_drop < 1 and patience >= 1 are required")
        if self.edge_arch not in ("paper", "grid"):
            raise ValueError(f"edge_arch must be 'paper' or 'grid', got {self.edge_arch!r}")
        if self.angle_loss < 0 or (self.angle_loss and self.edge_arch == "paper"):
            raise ValueError("angle_loss >= 0 is required, and it applies to the grid arch only (the paper's "
                             "nets keep PyBrain's error)")
        if self.grid_channels < 1 or self.grid_hidden < 1 or self.grid_members < 1:
            raise ValueError("grid_channels, grid_hidden and grid_members must be >= 1")
        if (self.grid_members > 1 or self.grid_mirror_mean) and self.edge_arch != "grid":
            raise ValueError("grid_members and grid_mirror_mean apply to the grid arch only")
        if self.val_split not in ("gesture", "actor"):
            raise ValueError(f"val_split must be 'gesture' or 'actor', got {self.val_split!r}")
        if min(self.aug_gain_log_std, self.aug_noise_std) < 0 or not 0 <= self.aug_rf_dropout < 1 \
                or not 0 <= self.aug_shift <= 1:
            raise ValueError("aug_gain_log_std, aug_noise_std >= 0 and aug_rf_dropout in [0, 1[, aug_shift in "
                             "[0, 1] are required")
        if self.edge_arch == "grid" and self.schedule == "paper":
            raise ValueError("the grid arch trains with the early-stop schedule only")

    @staticmethod
    def paper(epochs: int = 10000, seed: int = 0) -> TrainConfig:
        return TrainConfig(schedule="paper", lr=0.05, epochs=epochs, batch_size=1, flow_batch_size=1,
                           weight_decay=0.0, lr_drops=0, seed=seed)
