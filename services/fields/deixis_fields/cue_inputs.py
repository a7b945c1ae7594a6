"""A negative result, kept opt-in: transforms of a protocol's idealised pointing inputs that put the cue into the
inputs rather than the fields (tried on the inputs before the fields had a memory; docs/results/cueing.md).

Why they are a negative result: `--trace-ms` adds a held input at the cued place through the target
period, and any held input cues (the hand-stays runs had shown it), so the cueing they gave was built in; on the
paper's protocols they left every incongruent trial that saccaded before the trace changed anything unchanged to
the step, so "the scenarios still hold" checked nothing. The cueing model (models/cueing.toml) carries the cue
by the fields' own dynamics instead: a memory trace over the pointing field (traces.py), laid down only where
the edge and flow inputs together ignite a peak. Off unless asked (`deixis fields simulate|sweep|cueing
--gate-edge-ms T --trace-ms T`); the shipped protocols, figures, the cueing model and the golden test do not go
through them.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from typing import Any

from .spec import ProtocolSpec, SpecError


def merged(spans: Iterable[tuple[int, int]]) -> list[tuple[int, int]]:
    """Step windows [on, off) in order, the empty ones dropped and the overlapping or touching ones joined."""
    out: list[list[int]] = []
    for on, off in sorted(spans):
        if on >= off:
            continue
        if out and on <= out[-1][1]:
            out[-1][1] = max(out[-1][1], off)
        else:
            out.append([on, off])
    return [(on, off) for on, off in out]


def gate_edge_by_flow(protocols: ProtocolSpec, after_ms: int) -> ProtocolSpec:
    """Every protocol with its `edge` stimuli seen only while the hand moves or `after_ms` steps after it moved.

    An opt-in change of the inputs (off by default; `deixis fields simulate|cueing --gate-edge-ms T`): each edge
    stimulus's window [t_on, t_off) is intersected with [t_on, t_off + after_ms) of every `flow` stimulus of the
    same protocol (pieces that overlap are merged; no flow stimulus: no edge). The principle of the live service's
    eyes.py rule 5 (a held hand carries no news), applied to the field model's idealised inputs.
    """
    if after_ms < 0:
        raise SpecError(f"the edge gate's after_ms must be >= 0, got {after_ms}")
    data = copy.deepcopy(protocols.data)
    for name in protocols.names:
        cond, table = protocols.condition(name), data["protocols"][name]
        flows = sorted((f.t_on, f.t_off + after_ms) for f in cond.stimuli if f.input == "flow")
        stimuli = []
        for raw, s in zip(table.get("stimuli", []), cond.stimuli, strict=True):
            if s.input != "edge":
                stimuli.append(raw)
                continue
            pieces = merged([(max(s.t_on, lo), min(s.t_off, hi)) for lo, hi in flows])
            stimuli.extend({**raw, "t_on": on, "t_off": off} for on, off in pieces)
        if "stimuli" in table:
            table["stimuli"] = stimuli
    return ProtocolSpec(data, source=f"{protocols.source} (edge gated by flow, +{after_ms} ms)",
                        params=dict(protocols.params))


TRACE_INPUT = "flow"  # the channel that carries the coincidence trace (docs/results/cueing.md: why the flow)
SAME_PLACE = 0.1  # rad: an edge and a flow this close point at the same place


def coincidence_trace(protocols: ProtocolSpec, hold_ms: int, *, from_start: bool = False,
                      amplitude: float = 1.0) -> ProtocolSpec:
    """Every protocol plus a memory of where the moving finger pointed, held `hold_ms` steps past the motion.

    An opt-in change of the inputs (off by default; `deixis fields simulate|sweep|cueing --trace-ms T`): wherever
    an `edge` and a `flow` stimulus of one protocol are on together at the same place (positions within
    `SAME_PLACE` rad: the hand moving the way it points), a `flow` stimulus (TRACE_INPUT) at the edge's position
    is added, on from the overlap's end to its end + hold_ms (`from_start`: from the overlap's start; the
    stimuli sum, so during the overlap that doubles the flow), NOT cut when the hand goes. Traces at one place
    that overlap are merged. An edge alone (static pointing), a flow alone (motion) or an edge and a flow at
    different places (the hand moving against its finger) start no trace: by construction, not by the fields.
    """
    if isinstance(hold_ms, bool) or not isinstance(hold_ms, int) or hold_ms < 0:
        raise SpecError(f"the coincidence trace's hold_ms must be an integer >= 0 (ms = steps), got {hold_ms!r}")
    data = copy.deepcopy(protocols.data)
    for name in protocols.names:
        cond, table = protocols.condition(name), data["protocols"][name]
        edges = [s for s in cond.stimuli if s.input == "edge"]
        flows = [s for s in cond.stimuli if s.input == "flow"]
        windows: dict[float, list[tuple[int, int]]] = {}
        for e in edges:
            for f in flows:
                on, off = max(e.t_on, f.t_on), min(e.t_off, f.t_off)
                if on >= off or abs(e.position - f.position) > SAME_PLACE:
                    continue
                lo, hi = (on if from_start else off), off + hold_ms
                if lo < hi:
                    windows.setdefault(e.position, []).append((lo, hi))
        added: list[dict[str, Any]] = []
        for position, spans in windows.items():
            added.extend({"input": TRACE_INPUT, "position": position, "amplitude": amplitude, "t_on": lo,
                          "t_off": hi} for lo, hi in merged(spans))
        if added:
            table["stimuli"] = [*table.get("stimuli", []), *added]
    return ProtocolSpec(data, source=f"{protocols.source} (coincidence trace, +{hold_ms} ms)",
                        params=dict(protocols.params))
