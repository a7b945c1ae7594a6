"""`deixis fields sweep`: the object and the pointed place over a grid, built from a template condition."""

import json
import math

import numpy as np
import pytest

from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
from deixis_fields.trial import TrialSetup, run_condition
from deixis_lab.fields.sweep import cell_name, parse_positions, sweep, sweep_protocols
from deixis_runtime.cli import main

BALL, ELSEWHERE = -2 * math.pi / 3, -math.pi / 6


def test_positions_parse_expressions_and_none_and_reject_the_rest():
    assert parse_positions("-2*pi/3, none,-0.5", "--objects", -math.pi, 0) == [BALL, None, -0.5]
    with pytest.raises(SpecError, match="'abc' is not a position"):
        parse_positions("abc", "--objects", -math.pi, 0)
    with pytest.raises(SpecError, match="outside the model's space"):
        parse_positions("-pi/2,1", "--objects", -math.pi, 0)
    with pytest.raises(SpecError, match="empty position"):
        parse_positions("-1,", "--pointing", -math.pi, 0)


def test_cells_move_the_template_stimuli_and_keep_their_timing():
    protocols = ProtocolSpec.load("paper")
    grid = sweep_protocols(protocols, "congruent", [BALL, None], [None, ELSEWHERE])
    cell = grid.condition(cell_name(BALL, ELSEWHERE))
    by_input = {s.input: s for s in cell.stimuli}
    template = {s.input: s for s in protocols.condition("congruent").stimuli}
    assert by_input["object"].position == BALL and by_input["edge"].position == by_input["flow"].position == ELSEWHERE
    for name in ("edge", "flow", "gaze_drive"):
        assert (by_input[name].t_on, by_input[name].t_off) == (template[name].t_on, template[name].t_off)
    assert cell.scoring.target == BALL and cell.scoring.competitor == ELSEWHERE
    alone = grid.condition(cell_name(BALL, None))
    assert {s.input for s in alone.stimuli} == {"gaze_drive", "object"} and alone.scoring.competitor is None
    nobody = grid.condition(cell_name(None, ELSEWHERE))
    assert {s.input for s in nobody.stimuli} == {"gaze_drive", "edge", "flow"} and nobody.scoring.target == ELSEWHERE
    with pytest.raises(SpecError, match="needs an 'object' stimulus"):
        sweep_protocols(protocols, "object", [BALL], [None])
    with pytest.raises(SpecError, match="unknown template"):
        sweep_protocols(protocols, "sideways", [BALL], [None])


@pytest.mark.slow  # a calibration-length run (~35 s)
def test_the_paper_cells_are_the_paper_scenarios_and_keep_their_order():
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    n, seed = 24, 4
    alone, congruent, incongruent = sweep(TrialSetup(model, protocols, seed), [BALL], [None, BALL, ELSEWHERE], n)
    for cell, name in ((alone, "object"), (incongruent, "incongruent")):  # the same stimuli: the same trials
        res = run_condition(TrialSetup(model, protocols, seed), name, n)
        assert cell.onset_median == np.median(res.onset[res.onset >= 0]) and cell.saccades == (res.onset >= 0).sum()
    assert congruent.onset_median < alone.onset_median < incongruent.onset_median
    assert alone.to_object == 1.0 and congruent.to_object > 0.9
    assert incongruent.to_object < 1.0 and incongruent.to_object + incongruent.to_pointing + \
        incongruent.elsewhere + incongruent.no_saccade == pytest.approx(1.0)


def test_the_cli_prints_json_and_the_grids(tmp_path, capsys):
    png = tmp_path / "sweep.png"
    assert main(["fields", "sweep", "--objects=-pi/2", "--pointing=none,-pi/6", "--trials", "6", "--seed", "2",
                 "--json", "--plot", str(png), "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["objects"] == [-math.pi / 2] and out["pointing"] == [None, ELSEWHERE] and len(out["cells"]) == 2
    fovea, pointed = out["cells"]  # the object already at the fovea: the motor field is held down there
    assert fovea["to_object"] == 0.0 and pointed["to_object"] == 0.0
    assert all(sum(c[k] for k in ("to_object", "to_pointing", "elsewhere", "no_saccade")) == pytest.approx(1.0)
               for c in out["cells"])
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000
    assert main(["fields", "sweep", "--objects=-2*pi/3", "--pointing=none", "--trials", "2", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "first-saccade onset" in text and "100/0/0" in text


@pytest.mark.parametrize("argv,msg", [
    (["--objects=abc"], "--objects: 'abc' is not a position"),
    (["--pointing=2"], "outside the model's space"),
    (["--template", "object"], "needs an 'object' stimulus"),
    (["--trials", "0"], "--trials must be >= 1"),
])
def test_the_cli_rejects_bad_arguments_clearly(capsys, argv, msg):
    assert main(["fields", "sweep", *argv, "--no-progress"]) == 2
    assert msg in capsys.readouterr().err


def test_the_sweep_reads_angles_as_every_cli_does():
    """One angle syntax for every CLI (deixis_runtime.angles): `-2pi/3` and `-2*pi/3` alike, `none` kept."""
    import math

    from deixis_lab.fields.sweep import parse_positions
    from deixis_runtime.angles import parse_angle

    got = parse_positions("-2pi/3, -2*pi/3, none, -0.5", "--objects", -math.pi, 0.0, parse_angle)
    assert got == [-2 * math.pi / 3, -2 * math.pi / 3, None, -0.5]
