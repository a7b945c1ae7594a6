"""The protocol file beside a model: timed stimuli per condition, the saccade detector, the stop rule, scoring.

COSIVINA keeps all of this in the user's script; here it is data, so a condition is a name in a file and the
service, the CLI and the experiment runner all run the same trial logic. Times are model steps (1 ms): the step
that integrates is t = 1, 2, ...; a stimulus is on for t_on <= t < t_off (IOWA's [t_on, t_off − 1]).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .keys import SpecError, build, check_keys, check_table, evaluate, integer, key, text
from .spec import MODELS_DIR, read_table


@dataclass(frozen=True)
class Stimulus:
    """One input channel switched on with a position (model coordinates), amplitude and, for boxes, width."""

    input: str = key(help="the model's input channel (model file `[inputs]`)", read=text)
    position: float = key(0.0, help="where, in model coordinates")
    amplitude: float = key(1.0, help="strength (× the channel's amplitude)")
    width: int = key(1, help="a box's width in samples", read=integer)
    t_on: int = key(1, help="first step it is on", read=integer)
    t_off: int = key(10**9, help="first step it is off again", read=integer)
    y: float = key(0.0, help="where along a 2-D space's second dimension (retina: elevation, degrees)")
    direction: float = key(0.0, help="a ray's direction, an image angle in rad (retina's pointing)")


@dataclass(frozen=True)
class Saccade:
    """Reset-node thresholds on f(r) and the motor field whose output is the population-vector metric."""

    node: str = key("r", help="the reset node whose output f(r) starts and ends a saccade", read=text)
    motor: str = key("s", help="the motor field whose output gives the metric and the landing", read=text)
    onset: float = key(0.95, help="a saccade starts when f(node) reaches this")
    offset: float = key(0.05, help="and ends when f(node) falls below this")
    gain: float = key(0.0015, help="c_sacc of the IOWA amplitude c_sacc·Σ x·f(s)")


@dataclass(frozen=True)
class Scoring:
    """How a trial is scored: RT from an origin step, a validity window, and what counts as correct.

    `rt_from` is "offset" (IOWA's code) or "onset" (the paper's "saccade signal at t"). `correct` is
    "amplitude_positive" (IOWA: the saccade goes right) or "landing_near" (the landing angle lies
    within `tolerance` of `target`); `competitor` names a second location to report the share won by each.
    """

    rt_from: str = "offset"
    rt_origin_step: int = 0
    latency_steps: int = 0
    rt_min: float = float("-inf")
    rt_max: float = float("inf")
    correct: str = "amplitude_positive"
    target: float | None = None
    competitor: float | None = None
    tolerance: float = 0.0


@dataclass(frozen=True)
class Condition:
    """One named protocol: its stimuli, its length and its scoring."""

    name: str
    t_max: int
    stimuli: tuple[Stimulus, ...]
    scoring: Scoring
    doc: str = ""

    def change_steps(self) -> list[int]:
        """Steps at which the set of active stimuli changes, within 1..t_max."""
        steps = {1}
        for s in self.stimuli:
            steps.update(t for t in (s.t_on, s.t_off) if 1 <= t <= self.t_max)
        return sorted(steps)

    def active(self, t: int) -> list[Stimulus]:
        return [s for s in self.stimuli if s.t_on <= t < s.t_off]


@dataclass
class ProtocolSpec:
    """A validated protocol file: shared saccade detector, stop rule and scoring, and named conditions."""

    data: dict[str, Any]
    source: str = "<dict>"
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.data = copy.deepcopy(self.data)
        d, src = self.data, self.source
        check_keys(d, {"model", "doc", "saccade", "stop", "scoring", "protocols"}, {"protocols"}, src)
        check_table(Saccade, d.get("saccade", {}), f"{src}: saccade")
        check_keys(d.get("stop", {}), {"first_saccade"}, set(), f"{src}: stop")
        check_table(Scoring, d.get("scoring", {}), f"{src}: scoring")  # every key has a default: none required
        check_keys(d["protocols"], set(d["protocols"]), set(), f"{src}: protocols")
        for name in d["protocols"]:
            self.condition(name)  # fail now on a bad condition

    @classmethod
    def load(cls, path_or_name: str | Path) -> ProtocolSpec:
        """A protocol file by path, or the shipped one of a model by its name (`iowa`, `paper`)."""
        path = Path(path_or_name)
        if not path.suffix and not path.exists():
            path = MODELS_DIR / f"{path_or_name}.protocol.toml"
        return cls(read_table(path), source=str(path))

    @property
    def names(self) -> list[str]:
        return list(self.data["protocols"])

    @property
    def first_saccade(self) -> bool:
        return bool(self.data.get("stop", {}).get("first_saccade", True))

    def saccade(self) -> Saccade:
        saccade: Saccade = build(Saccade, self.data.get("saccade", {}), self.params, f"{self.source}: saccade")
        return saccade

    def _scoring(self, table: dict[str, Any], where: str) -> Scoring:
        out: dict[str, Any] = {}
        for k, v in table.items():
            if k == "rt_from":
                if v not in ("onset", "offset"):
                    raise SpecError(f"{where}.rt_from: must be 'onset' or 'offset'")
                out[k] = v
            elif k == "correct":
                if v not in ("amplitude_positive", "landing_near"):
                    raise SpecError(f"{where}.correct: must be 'amplitude_positive' or 'landing_near'")
                out[k] = v
            elif k in ("rt_origin_step", "latency_steps"):
                out[k] = int(evaluate(v, self.params, f"{where}.{k}"))
            else:
                out[k] = evaluate(v, self.params, f"{where}.{k}")
        return Scoring(**out)

    def condition(self, name: str) -> Condition:
        """The named condition, its numbers evaluated."""
        src = self.source
        if name not in self.data["protocols"]:
            raise SpecError(f"{src}: unknown protocol {name!r} (known: {', '.join(self.data['protocols'])})")
        table = self.data["protocols"][name]
        where = f"{src}: protocols.{name}"
        check_keys(table, {"t_max", "stimuli", "scoring", "doc"}, {"t_max"}, where)
        check_table(Scoring, table.get("scoring", {}), f"{where}.scoring")
        scoring = self._scoring({**self.data.get("scoring", {}), **table.get("scoring", {})}, f"{where}.scoring")
        stimuli = []
        for i, s in enumerate(table.get("stimuli", [])):
            stimuli.append(build(Stimulus, s, self.params, f"{where}.stimuli[{i}]"))
        t_max = int(evaluate(table["t_max"], self.params, f"{where}.t_max"))
        if t_max < 1:
            raise SpecError(f"{where}.t_max: must be >= 1")
        return Condition(name, t_max, tuple(stimuli), scoring, str(table.get("doc", "")))
