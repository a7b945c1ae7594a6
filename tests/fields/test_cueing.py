"""The paper model at the infants' ages, and the pointing-cueing task."""

import json
import math

import pytest

from deixis_fields.service.record import InputRecord, start
from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
from deixis_lab.cueing.study import HANDS, KINDS, MIRRORED, SOAS, pattern, protocol_name, run_cueing, with_mirrors
from deixis_runtime.cli import main

IOWA_KEYS = ("c_aa_exc", "c_aa_inh", "c_aa_gi", "c_ss_exc", "c_ss_gi", "c_sa", "c_rs", "c_sr_gi", "c_ar_gi",
             "q_a", "q_s")


@pytest.mark.parametrize("age", ["5", "7", "10"])
def test_the_paper_model_at_an_age_has_the_iowa_elements_of_that_age_and_shared_couplings(age):
    paper, iowa = ModelSpec.load("paper", variant=age).params(), ModelSpec.load("iowa", variant=age).params()
    assert {k: paper[k] for k in IOWA_KEYS} == {k: iowa[k] for k in IOWA_KEYS}
    default = ModelSpec.load("paper").params()
    new = set(default) - set(iowa)
    assert new and {k: paper[k] for k in new} == {k: default[k] for k in new}


def test_the_paper_model_defaults_to_10_months_the_calibrated_age():
    assert ModelSpec.load("paper").variant == "10"
    assert ModelSpec.load("paper").params() == ModelSpec.load("paper", variant="10").params()


def test_a_record_keeps_its_age_and_replays_at_it(tmp_path):
    rec = InputRecord("paper", seed=3, trial=1, variant="5")
    rec.add(0, 10, {"object": (-2.0, 1.0), "edge": None, "flow": None, "fixation": None})
    path = tmp_path / "r.json"
    rec.write(path)
    assert json.loads(path.read_text())["variant"] == "5"
    live, _ = start(path, protocols=ProtocolSpec.load("paper"))
    assert live.model.variant == "5"
    old = InputRecord("paper", seed=3, trial=1)  # a record from before the ages: the default
    assert "variant" not in old.to_dict()


CUED, OTHER = -5 * math.pi / 6, -math.pi / 6
CUES = {"none": {}, "dynamic": {"edge": CUED, "flow": CUED}, "static": {"edge": CUED}, "motion": {"flow": CUED},
        "against": {"edge": CUED, "flow": OTHER}}


@pytest.mark.parametrize("hand", HANDS)
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("soa", SOAS)
def test_the_cueing_protocols_time_the_fixation_cue_and_target_and_place_the_target_by_congruence(hand, kind, soa):
    protocols = ProtocolSpec.load("cueing")
    t_cue, t_target = 501, 501 + soa
    for congruent in ((True,) if kind == "none" else (True, False)):
        cond = protocols.condition(protocol_name(kind, soa, congruent, hand))
        by = {s.input: s for s in cond.stimuli}
        assert set(by) == {"gaze_drive", "fixation_drive", "object", *CUES[kind]}
        assert (by["fixation_drive"].amplitude, by["fixation_drive"].t_on, by["fixation_drive"].t_off) == \
            (7, 1, t_target)  # the hand is fixated until the target comes
        target = by["object"]
        assert target.position == pytest.approx(CUED if congruent else OTHER) and target.t_on == t_target
        assert cond.scoring.target == target.position and cond.scoring.rt_origin_step == t_target
        assert cond.t_max == t_target + 2000
        for name, where in CUES[kind].items():
            s = by[name]
            assert s.position == pytest.approx(where) and s.t_on == t_cue
            if hand == "goes":  # the hand goes as the target comes; the flow is a reach's 200 steps at most
                want = min(t_cue + 200, t_target) if name == "flow" else t_target
            else:  # the hand stays, holding its pose; the flow lasts the whole reach
                want = t_cue + 200 if name == "flow" else 10**9
            assert s.t_off == want


def test_the_mirror_images_cue_the_right_and_keep_the_levels_and_timing():
    protocols = ProtocolSpec.load("cueing")
    grid = with_mirrors(protocols, -math.pi, 0.0)
    name = protocol_name("against", 500, False)
    cond, mirror = grid.condition(name), grid.condition(name + MIRRORED)
    for s, m in zip(cond.stimuli, mirror.stimuli, strict=True):
        assert (s.input, s.t_on, s.t_off, s.amplitude) == (m.input, m.t_on, m.t_off, m.amplitude)
        want = -math.pi - s.position if s.input in ("object", "edge", "flow") else s.position
        assert m.position == pytest.approx(want)
    assert mirror.scoring.target == pytest.approx(CUED) and cond.scoring.target == pytest.approx(OTHER)
    with pytest.raises(SpecError, match="no cueing protocol"):
        protocol_name("wave", 100)


def test_the_cli_prints_the_cueing_table_as_json(capsys):
    assert main(["fields", "cueing", "--age", "7", "--trials", "2", "--seed", "1", "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["model"], out["age"], out["hand"], out["trials"], out["seed"]) == ("paper", "7", "goes", 2, 1)
    assert len(out["cells"]) == 2 + 4 * 2 * 2 and len(out["effects"]) == 4 * 2
    for cell in out["cells"]:
        assert cell["trials"] == 2 and cell["anticipations"] + cell["saccades"] <= 2
        assert cell["to_target"] <= cell["saccades"]
    assert set(out["pattern"]) == {"100", "500"} and "dynamic_cues" in out["pattern"]["100"]
    assert main(["fields", "cueing", "--hand", "sideways", "--trials", "2", "--no-progress"]) == 2
    assert "--hand" in capsys.readouterr().err


@pytest.mark.slow  # a study's result (5 cue conditions x 16 trials, ~13 s): the slow tier keeps it
def test_the_model_s_cueing_pattern_on_a_few_trials_is_not_the_infants():
    """What the shipped calibration does (10 months, SOA 100, 16 trials a cell, seed 0): when the hand stays, a
    static hand cues as much as a dynamic one, and so does a hand moving against its finger (the edge input
    decides), motion alone does not; when the hand goes with the target's onset, not even dynamic pointing cues
    (the pointing field forgets within milliseconds). The infants: dynamic yes, static and against no."""
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("cueing")
    _, stays = run_cueing(model, protocols, 16, 0, hand="stays", kinds=("dynamic", "static", "motion", "against"),
                          soas=(100,))
    by = {e.kind: e for e in stays}
    for kind in ("dynamic", "static", "against"):
        assert by[kind].ci95[0] > 0 and by[kind].median > 200  # a strong cue
    assert by["static"].median > by["dynamic"].median / 3  # not the infants' pattern: the static hand cues
    assert by["motion"].ci95[0] < 0 < by["motion"].ci95[1]
    checks = pattern(stays)["100"]
    assert checks["dynamic_cues"] and not checks["static_does_not"] and not checks["against_does_not"]
    (goes,) = run_cueing(model, protocols, 16, 0, hand="goes", kinds=("dynamic",), soas=(100,))[1]
    assert goes.ci95[0] < 0 < goes.ci95[1] and abs(goes.median) < by["dynamic"].median / 3


def test_a_cueing_design_in_chunks_on_an_executor_is_the_design_and_a_rerun_resumes(tmp_path):
    from deixis_fields.executor import Executor

    model, grid = ModelSpec.load("paper", variant="7"), ProtocolSpec.load("cueing")
    kw = dict(kinds=("none", "dynamic"), soas=(100,))
    plain = run_cueing(model, grid, 3, 2, **kw)
    stream = tmp_path / "c.jsonl"
    with Executor() as ex:
        assert run_cueing(model, grid, 3, 2, **kw, executor=ex, chunk=1, stream=stream) == plain
    # 3 cells x (2 + 1 trials as chunks of 1) + the header; a rerun takes every chunk from the file
    assert len(stream.read_text().splitlines()) == 1 + 3 * 3
    seen: list[int] = []
    with Executor() as ex:
        assert run_cueing(model, grid, 3, 2, **kw, executor=ex, chunk=1, stream=stream, progress=seen.append) == plain
    assert sum(seen) == 9 and ex.placed == {}
