"""The opt-in transforms of the pointing inputs (cue_inputs.py): the flow-gated edge (the edge seen only
while the hand moves or T ms after) and the coincidence memory trace (where the edge and the flow coincide, a flow
input held T ms)."""

import json

import pytest

from deixis_fields.cue_inputs import coincidence_trace, gate_edge_by_flow
from deixis_fields.spec import MODELS_DIR, ProtocolSpec, SpecError
from deixis_runtime.cli import main


def _windows(protocols, name, channel):
    return [(s.t_on, s.t_off) for s in protocols.condition(name).stimuli if s.input == channel]


def _added(plain, traced, name):
    """The stimuli the trace added (it only appends)."""
    before = plain.condition(name).stimuli
    after = traced.condition(name).stimuli
    assert after[:len(before)] == before
    return [(s.input, s.position, s.t_on, s.t_off) for s in after[len(before):]]


def _spec(stimuli):
    return ProtocolSpec({"protocols": {"p": {"t_max": 3000, "stimuli": stimuli}}})


# --- the flow-gated edge -------------------------------------------------------------------------------------

@pytest.mark.parametrize("after", [0, 100, 300])
def test_the_paper_scenarios_edge_lasts_the_reach_and_t_more_and_the_rest_is_unchanged(after):
    paper = ProtocolSpec.load("paper")
    gated = gate_edge_by_flow(paper, after)
    for name in ("congruent", "incongruent", "pointing_only"):
        assert _windows(gated, name, "edge") == [(101, 301 + after)]
        assert _windows(gated, name, "flow") == _windows(paper, name, "flow")
        assert [s for s in gated.condition(name).stimuli if s.input != "edge"] == \
            [s for s in paper.condition(name).stimuli if s.input != "edge"]
    assert gated.condition("object") == paper.condition("object")
    assert paper.condition("congruent").stimuli[2].t_off == 10**9  # the shipped protocol is left as it was


def test_the_cueing_kinds_static_loses_its_edge_against_keeps_it_while_the_hand_moves():
    cueing = ProtocolSpec.load(MODELS_DIR / "cueing.protocol.toml")
    gated = gate_edge_by_flow(cueing, 0)
    assert _windows(gated, "cue_static_soa500_congruent_stays", "edge") == []
    assert _windows(gated, "cue_dynamic_soa500_congruent_stays", "edge") == [(501, 701)]
    assert _windows(gated, "cue_against_soa500_congruent_stays", "edge") == [(501, 701)]
    assert _windows(gated, "cue_dynamic_soa100_congruent", "edge") == [(501, 601)]  # the hand goes: cut anyway
    assert _windows(gate_edge_by_flow(cueing, 100), "cue_dynamic_soa500_congruent", "edge") == [(501, 801)]


def test_several_flows_gate_into_merged_pieces_and_a_bad_after_is_refused():
    spec = _spec([{"input": "edge", "t_on": 1, "t_off": 2000},
                  {"input": "flow", "t_on": 100, "t_off": 200}, {"input": "flow", "t_on": 250, "t_off": 300},
                  {"input": "flow", "t_on": 900, "t_off": 1000}])
    assert _windows(gate_edge_by_flow(spec, 60), "p", "edge") == [(100, 360), (900, 1060)]
    assert _windows(gate_edge_by_flow(_spec([{"input": "edge", "t_on": 1}]), 300), "p", "edge") == []
    with pytest.raises(SpecError):
        gate_edge_by_flow(spec, -1)


# --- the coincidence trace ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cueing():
    return ProtocolSpec.load(MODELS_DIR / "cueing.protocol.toml")


@pytest.mark.parametrize("hold", [300, 600])
def test_dynamic_pointing_gets_a_trace_past_the_hands_going(cueing, hold):
    traced = coincidence_trace(cueing, hold)
    for congruent in ("congruent", "incongruent"):
        # SOA 100, the hand goes at 601 with the target: edge and flow 501-601, the trace from 601 on, not cut
        name = f"cue_dynamic_soa100_{congruent}"
        (trace,) = _added(cueing, traced, name)
        assert trace[0] == "flow" and trace[2:] == (601, 601 + hold)
        assert trace[1] == cueing.condition(name).stimuli[2].position  # at the edge's place (the cued side)
        assert _windows(traced, name, "edge") == [(501, 601)]  # the cue itself still goes with the hand
        # SOA 500: the reach's flow 501-701 (the edge on to 1001): the trace from the flow's end
        (trace,) = _added(cueing, traced, f"cue_dynamic_soa500_{congruent}")
        assert trace[2:] == (701, 701 + hold)
        (trace,) = _added(cueing, traced, f"cue_dynamic_soa500_{congruent}_stays")
        assert trace[2:] == (701, 701 + hold)


def test_static_motion_against_and_none_get_no_trace(cueing):
    traced = coincidence_trace(cueing, 1000)
    for kind in ("static", "motion", "against"):
        for soa in (100, 500):
            for suffix in ("congruent", "incongruent", "congruent_stays", "incongruent_stays"):
                name = f"cue_{kind}_soa{soa}_{suffix}"
                assert traced.condition(name) == cueing.condition(name), name
    for soa in (100, 500):
        assert traced.condition(f"cue_none_soa{soa}") == cueing.condition(f"cue_none_soa{soa}")


def test_protocols_without_flow_are_unchanged_and_the_paper_scenarios_get_their_trace():
    paper = ProtocolSpec.load("paper")
    traced = coincidence_trace(paper, 600)
    for name in ("background", "object"):
        assert traced.condition(name) == paper.condition(name)
    for name in ("congruent", "incongruent", "pointing_only"):
        (trace,) = _added(paper, traced, name)
        assert trace[2:] == (301, 901)  # edge 101-end and flow 101-301 coincide 101-301
    assert _added(paper, coincidence_trace(paper, 600, from_start=True), "congruent")[0][2:] == (101, 901)
    assert paper.condition("congruent") == ProtocolSpec.load("paper").condition("congruent")  # left as it was
    assert coincidence_trace(paper, 0).condition("congruent") == paper.condition("congruent")  # T = 0: nothing


def test_same_place_within_a_tenth_of_a_radian_overlaps_merge_and_the_gate_commutes_with_it(cueing):
    spec = _spec([{"input": "edge", "position": -1.0, "t_on": 100, "t_off": 2000},
                  {"input": "flow", "position": -1.05, "t_on": 100, "t_off": 200},
                  {"input": "flow", "position": -1.0, "t_on": 250, "t_off": 300},
                  {"input": "flow", "position": -1.3, "t_on": 900, "t_off": 1000}])  # 0.3 rad off: no trace
    traced = coincidence_trace(spec, 100)
    assert _added(spec, traced, "p") == [("flow", -1.0, 200, 400)]
    assert _windows(coincidence_trace(_spec([{"input": "flow", "t_on": 1, "t_off": 50}]), 300), "p", "flow") == [
        (1, 50)]
    name = "cue_dynamic_soa500_congruent_stays"
    both = coincidence_trace(gate_edge_by_flow(cueing, 0), 600)
    assert _windows(both, name, "edge") == [(501, 701)]
    assert _windows(both, name, "flow") == [(501, 701), (701, 1301)]


@pytest.mark.parametrize("bad", [-1, 1.5, "600", True, None])
def test_a_bad_hold_is_a_clear_error(cueing, bad):
    with pytest.raises(SpecError, match="hold_ms"):
        coincidence_trace(cueing, bad)


@pytest.mark.parametrize("flag, value, named", [("--gate-edge-ms", "0", "after_ms"), ("--trace-ms", "1000", "hold_ms")])
def test_each_cli_flag_changes_simulate_and_is_off_by_default(capsys, flag, value, named):
    argv = ["fields", "simulate", "--model", "paper", "--protocol", "pointing_only", "--trials", "2", "--json",
            "--no-progress"]
    assert main(argv) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*argv, flag, value]) == 0
    changed = json.loads(capsys.readouterr().out)
    assert plain != changed
    assert main([*argv, flag, "-5"]) == 2
    assert named in capsys.readouterr().err
