"""The opt-in flow-gated edge input (issue 18): the edge seen only while the hand moves or T ms after."""

import json

import pytest

from deixis_fields.cue_inputs import gate_edge_by_flow
from deixis_fields.protocol import ProtocolSpec
from deixis_fields.spec import MODELS_DIR, SpecError
from deixis_runtime.cli import main


def _windows(protocols, name, channel):
    return [(s.t_on, s.t_off) for s in protocols.condition(name).stimuli if s.input == channel]


def _spec(stimuli):
    return ProtocolSpec({"protocols": {"p": {"t_max": 3000, "stimuli": stimuli}}})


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


def test_the_cli_flag_gates_simulate_and_is_off_by_default(capsys):
    argv = ["fields", "simulate", "--model", "paper", "--protocol", "pointing_only", "--trials", "2", "--json",
            "--no-progress"]
    assert main(argv) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*argv, "--gate-edge-ms", "0"]) == 0
    gated = json.loads(capsys.readouterr().out)
    assert plain != gated
    assert main([*argv, "--gate-edge-ms", "-5"]) == 2
