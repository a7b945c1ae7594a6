"""How the eye-centred fields follow the eyes: the rules the live driver applies around each saccade.

Why these rules (services/fields/README.md, "Following the eyes", has the measurements): the perception and
pointing fields live on angles around the *current* image centre, so a saccade moves everything they hold.
Their peaks sustain themselves, so without a rule a peak at an object's old retinal angle survives the
saccade and drives the next one to where nothing is. The rules:

1. Saccadic suppression until the eyes land: from the onset of a saccade until `settle_s` of sim time after the
   frame that decided it (and the model's own saccade is over), the live inputs are off; frames seen while the
   eyes move carry nothing the model should integrate.
2. Release on landing: on the first frame after that, the fields named in `release` (the perception and
   pointing fields) go back to rest. Their polar coordinates cannot be remapped by a gaze shift (a shift of the
   image is no shift along the angle), so the honest choice is to let go and read the new view afresh; the
   attention and motor fields were already inhibited by the reset node during the saccade (IOWA §1.8).
3. A foveated object is fixation, not a place: an object within `fovea_radius_px` of the image centre has an
   angle that is noise (its residual offset), so it drives the fixation node x (I_x = `fixation_level`, the
   IOWA fixation stimulus) instead of a Gaussian in the perception field. The attention field's foveal bump
   from x is masked from the motor field, so a fixated object causes no saccade (IOWA §1.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from deixis_proto import DetectedObject


@dataclass(frozen=True)
class EyeRules:
    """The three rules' settings (a rule is off when its setting is 0 / empty)."""

    settle_s: float = 0.15
    fovea_radius_px: float = 16.0
    fixation_level: float = 7.0
    release: tuple[str, ...] = ("p", "ptr")

    def __post_init__(self) -> None:
        for name in ("settle_s", "fovea_radius_px", "fixation_level"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")

    def foveated(self, obj: DetectedObject) -> bool:
        """Is this object at fixation? (Unknown distance: no, its angle is all there is.)"""
        return obj.distance_px is not None and obj.distance_px <= self.fovea_radius_px


class Flight:
    """The state of rule 1: whether the eyes are taken to be moving, and until when."""

    def __init__(self, rules: EyeRules) -> None:
        self.rules = rules
        self.until_s: float | None = None
        self.saccades = 0
        self.landings = 0

    @property
    def moving(self) -> bool:
        return self.until_s is not None

    def start(self, frame_time_s: float) -> None:
        """A saccade began while integrating up to the frame at `frame_time_s` (the frame that carries it)."""
        self.saccades += 1
        self.until_s = frame_time_s + self.rules.settle_s

    def landed(self, frame_time_s: float, model_in_saccade: bool) -> bool:
        """True once, on the first frame the eyes are taken to have landed (then the fields are released)."""
        if self.until_s is None or model_in_saccade or frame_time_s < self.until_s - 1e-9:
            return False
        self.until_s = None
        self.landings += 1
        return True

    def reset(self) -> None:
        self.until_s = None
