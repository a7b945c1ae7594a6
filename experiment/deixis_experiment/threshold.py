"""When the saccade motor field first crosses threshold, to the step, from a trial's recorded inputs.

Why: the table's onset is the reset node's (the step the saccade command is decided), and the paper's
Figure 2 shows the attractor in s forming some steps before it; the activation snapshots on the bus come
once per frame (about 33 steps), too coarse for that gap. The fields service records the inputs it held per
step interval, so the trial is integrated again here one step at a time with the same model, seed and trial
(the same noise), and the first step with any u_s > 0 is read off. Replaying up to the crossing is enough:
nothing that happens after a saccade changes it.
"""

from __future__ import annotations

from pathlib import Path


def first_crossing(path: str | Path, field: str = "s", limit_steps: int = 20_000) -> int | None:
    """The first model step at which `field` is above 0 anywhere, replaying the recorded file; None if never."""
    from deixis_fields.service.record import hold, start

    live, data = start(path, first_saccade=True)
    for seg in data["segments"]:
        hold(live, seg)
        for _ in range(seg["to_step"] - seg["from_step"]):
            live.advance(1)
            if live.activations()[field].max() > 0:
                return live.step
            if live.step >= limit_steps:
                return None
    return None
