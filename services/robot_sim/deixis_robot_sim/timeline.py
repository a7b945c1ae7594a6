"""The person's timeline: gesture segments in order, each a kind, what it points at, a start and a duration.

Why segments: the paper's reach, a second gesture to another object and the cueing task's cues are one thing
seen at different times (the hand rests, reaches, holds, turns, retracts, appears or is away), so a scene is a
list of such parts, as dm_control builds a task from parts, and a new study adds a timeline, not a branch here.
The times are numbers or sums over the scenario's named times (`"onset_s + soa_s"`), so an override or the
scene variation changes one named time and every segment that uses it follows.

Rules (the same for every scene):
* A segment starts at its `start`, or when the one before it ends (`duration` after its own start). The
  current segment at time t is the last one in the list that has started; before the first has started the
  hand waits, still, where the first starts (the `rest` phase).
* A move (`reach`, `turn`, `retract`) blends its start pose into its end pose along Flash & Hogan's minimum-jerk
  profile over its duration; `reach` starts at its `pose` (a natural reach's start, back along the line to its
  target, `line`; on the table, `table`; the line mirrored, `mirror`) and ends at the hold pose for its target,
  `turn` goes from wherever the hand is to that hold pose, `retract` from wherever it is to its `pose` for its
  target. `hold` and `appear` (shown at the hold pose with no move before it) keep the hand on its target;
  `rest` keeps it at its `pose`; `away` takes the pointing arm out of view.
* Times compare with a 1 ns tolerance: frame times are sums of 1/fps, and 15 x (1/30) must count as 0.5 s. A
  segment's local time is its start's offset, chained through the segments that follow one another, so that
  every blend is computed from the same numbers whichever way a scene was written.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

EPS = 1e-9
KINDS = ("reach", "hold", "turn", "retract", "appear", "rest", "away")
MOVES = ("reach", "turn", "retract")
POSES = ("line", "table", "mirror")
PHASE = {"reach": "transport", "turn": "transport", "retract": "retract", "hold": "hold", "appear": "hold",
         "rest": "rest", "away": "none"}
AFTER = {"reach": "hold", "turn": "hold", "retract": "rest"}  # a move's phase once it has ended
_TERM = re.compile(r"\s*([+-])?\s*([A-Za-z_][A-Za-z0-9_]*|[0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*")

Time = float | str


def min_jerk(tau: float) -> float:
    """The minimum-jerk position profile 10t^3 - 15t^4 + 6t^5 on [0, 1], clamped outside."""
    t = min(1.0, max(0.0, tau))
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def seconds(value: Time, times: Mapping[str, float], what: str) -> float:
    """A time in seconds: a number, or a sum of named times and numbers evaluated left to right."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"{what} must be seconds or a sum of named times, got {value!r}")
    if not isinstance(value, str):
        return float(value)
    total: float | None = None
    pos = 0
    while pos < len(value):
        m = _TERM.match(value, pos)
        if m is None or m.end() == pos or (total is not None and m.group(1) is None):
            raise ValueError(f"{what}: cannot read {value!r} (write a sum like 'onset_s + soa_s')")
        sign, word = m.group(1), m.group(2)
        if word[0].isalpha() or word[0] == "_":
            if word not in times:
                raise ValueError(f"{what}: {word!r} is not one of the scenario's times {sorted(times)}")
            x = float(times[word])
        else:
            x = float(word)
        x = -x if sign == "-" else x
        total = x if total is None else total + x
        pos = m.end()
    if total is None:
        raise ValueError(f"{what} is empty")
    return total


def names_in(value: Time | None) -> set[str]:
    """The named times an expression uses."""
    if not isinstance(value, str):
        return set()
    return {w for _, w in _TERM.findall(value) if w[0].isalpha() or w[0] == "_"}


@dataclass(frozen=True)
class Segment:
    """One part of the timeline (see the module docstring): its kind, the target it points at (an object's or a
    target's name; None: the one before's), its start (None: when the one before ends), its duration (a move's
    is required; None elsewhere: until the next starts) and, for rest / reach / retract, its `pose`."""

    kind: str
    at: str | None = None
    start: Time | None = None
    duration: Time | None = None
    pose: str = "line"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown segment kind {self.kind!r}; the kinds are {', '.join(KINDS)}")
        if self.pose not in POSES:
            raise ValueError(f"segment pose must be one of {POSES}, got {self.pose!r}")
        if self.kind in MOVES and self.duration is None:
            raise ValueError(f"a {self.kind} segment needs a duration")


@dataclass(frozen=True)
class Resolved:
    """A segment with its target filled in and its times in seconds (start None: when the one before ends)."""

    kind: str
    at: str | None
    start_s: float | None
    duration_s: float | None
    pose: str


def resolve(segments: Sequence[Segment], times: Mapping[str, float]) -> tuple[Resolved, ...]:
    """Fill in targets (a segment without one points at the one before's, the first at the first named) and
    read the times; a move's duration must be positive, starts must not go back in time, and a segment that
    follows one with no end needs a start of its own."""
    first = next((s.at for s in segments if s.at is not None), None)
    out: list[Resolved] = []
    at, last_start, open_before = first, -math.inf, False
    for i, s in enumerate(segments):
        where = f"timeline[{i}] ({s.kind})"
        at = s.at if s.at is not None else at
        start = None if s.start is None else seconds(s.start, times, f"{where} start")
        dur = None if s.duration is None else seconds(s.duration, times, f"{where} duration")
        if dur is not None and not (math.isfinite(dur) and (dur > 0 if s.kind in MOVES else dur >= 0)):
            raise ValueError(f"{where}: duration must be a {'positive' if s.kind in MOVES else 'non-negative'} "
                             f"number of seconds, got {dur!r}")
        if start is not None:
            if not math.isfinite(start) or start < 0 or start < last_start:
                raise ValueError(f"{where}: start {start!r} s must be >= 0 and not before an earlier segment's")
            last_start = start
        elif open_before:
            raise ValueError(f"{where} follows a segment with no duration: give it a start")
        open_before = dur is None
        out.append(Resolved(s.kind, at, start, dur, s.pose))
    return tuple(out)


def starts_s(timeline: Sequence[Resolved]) -> list[float | None]:
    """Each segment's nominal start in seconds (None: never, after a segment with no end)."""
    out: list[float | None] = []
    for i, r in enumerate(timeline):
        if r.start_s is not None:
            out.append(r.start_s)
        elif i == 0:
            out.append(0.0)
        else:
            prev, d = out[-1], timeline[i - 1].duration_s
            out.append(None if prev is None or d is None else prev + d)
    return out


def current(timeline: Sequence[Resolved], t_s: float) -> tuple[int, float] | None:
    """The current segment at `t_s` and its local time (seconds since it started); None before the first."""
    found: tuple[int, float] | None = None
    local = started = None
    for i, r in enumerate(timeline):
        if r.start_s is not None:
            local, started = t_s - r.start_s, t_s >= r.start_s - EPS
        elif i == 0:
            local, started = t_s, True
        else:
            d = timeline[i - 1].duration_s
            assert local is not None  # set by the segment before
            if d is None:
                local, started = math.nan, False
            else:
                local, started = local - d, bool(started) and local >= d - EPS
        if started:
            found = (i, local)
    return found


def phase(timeline: Sequence[Resolved], t_s: float) -> tuple[int | None, str, float]:
    """The current segment (None before the first), its phase and the blend in [0, 1] from its start pose to its
    end pose: moves by the minimum-jerk profile while they last, 1 once ended; 0 before the first segment."""
    if not timeline:
        return None, "none", 0.0
    here = current(timeline, t_s)
    if here is None:
        return None, "rest", 0.0
    i, local = here
    r = timeline[i]
    if r.kind in MOVES:
        assert r.duration_s is not None
        if local < r.duration_s - EPS:
            return i, PHASE[r.kind], min_jerk(local / r.duration_s)
        return i, AFTER[r.kind], 1.0
    return i, PHASE[r.kind], 1.0


def shown(t_s: float, appear_s: float, vanish_s: float | None) -> bool:
    """Is something that appears at `appear_s` and vanishes at `vanish_s` (None: never) in view at `t_s`?"""
    return t_s >= appear_s - EPS and (vanish_s is None or t_s < vanish_s - EPS)


def point_segments(gesture: str, at: str, pose: str = "line", held: bool = False) -> tuple[Segment, ...]:
    """One pointing gesture as segments: `none` (nobody there: no segment), `rest` (the hand lies on the table),
    `point` (waiting at the reach's start until `onset_s`, the reach over `transport_s`, the hold to the end or,
    `held`, for `hold_s`, then back to the start over `retract_s`, and rest)."""
    if gesture == "none":
        return ()
    if gesture == "rest":
        return (Segment("rest", at=at, pose="table"),)
    if gesture != "point":
        raise ValueError(f"gesture must be one of none, rest, point, got {gesture!r}")
    reach = Segment("reach", at=at, start="onset_s", duration="transport_s", pose=pose)
    if not held:
        return reach, Segment("hold", at=at)
    return (reach, Segment("hold", at=at, duration="hold_s"),
            Segment("retract", at=at, duration="retract_s", pose=pose), Segment("rest", at=at, pose=pose))
