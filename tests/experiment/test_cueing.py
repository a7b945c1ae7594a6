"""The pipeline cueing task's bookkeeping (deixis_lab.cueing.pipeline): conditions, the target's onset step, scoring."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deixis_lab.cueing.pipeline import (
    Condition,
    Readout,
    conditions,
    readout_table,
    robot_settings,
    score,
    tabulate,
    target_step,
)
from deixis_proto import PointingEstimate, Stamp
from deixis_robot_sim.service import RobotSimConfig
from deixis_runtime.config import replace

LEFT, RIGHT = -5 * math.pi / 6, -math.pi / 6


def test_every_cell_has_its_left_and_mirrored_condition():
    cs = conditions()
    assert len(cs) == 2 * (2 + 4 * 2 * 2)  # none: 2 SOAs; 4 cue kinds x 2 SOAs x 2 congruences; x 2 sides
    assert len({c.name for c in cs}) == len(cs)
    inc = Condition("against", 100, False, right=False)
    assert inc.cued_rad == pytest.approx(LEFT) and inc.ball_rad == pytest.approx(RIGHT)
    assert inc.name == "cue_against_soa100_incongruent"
    mirrored = Condition("none", 500, None, right=True)
    assert mirrored.ball_rad == pytest.approx(RIGHT) and mirrored.name == "cue_none_soa500~right"


def test_the_target_drives_the_fields_from_the_protocols_step():
    """The first frame showing the ball (0.6 s, 1.0 s) acts from the next model step: the protocols' 601, 1001."""
    assert target_step(100) == 601 and target_step(500) == 1001
    assert target_step(100, fps=20) == 601 and target_step(150, fps=30) == 668  # 0.65 s -> frame 20 (0.667 s)


def test_each_condition_is_a_valid_robot_sim_setting():
    """As the process launcher hands them over: strings, where "none" is the cue kind, not a missing value."""
    for c in conditions():
        scn = replace(RobotSimConfig(), **{k: str(v) for k, v in robot_settings(c, 2, 0.4).items()}).load()
        assert scn.cue is not None and scn.cue.kind == c.kind and scn.cue.soa_s == c.soa / 1000
        assert scn.pointed_angle_rad == pytest.approx(c.cued_rad) and scn.ball_angle_rad == pytest.approx(c.ball_rad)


def test_score_measures_from_the_target_and_needs_the_target():
    rows = [{"trial": 0, "onset_step": 900, "winner": "ball"},  # to the target, 299 steps after it
            {"trial": 1, "onset_step": 900, "winner": "elsewhere"},  # after the target, elsewhere
            {"trial": 2, "onset_step": 550, "winner": "ball"},  # an anticipation
            {"trial": 3, "onset_step": None, "winner": None}]  # no saccade; trial 4 was never seen
    lat, after, before = score(rows, 5, 601)
    assert lat[0] == 299 and np.isnan(lat[1:]).all()
    assert after.tolist() == [True, True, False, False, False]
    assert before.tolist() == [False, False, True, False, False]


def test_tabulate_pairs_congruent_with_incongruent_trial_by_trial():
    def arrays(lat):
        lat = np.array(lat, float)
        return lat, np.isfinite(lat), np.zeros(lat.size, bool)

    scored = {Condition("dynamic", 100, True, False): arrays([100, 200]),
              Condition("dynamic", 100, True, True): arrays([300]),
              Condition("dynamic", 100, False, False): arrays([150, 260]),
              Condition("dynamic", 100, False, True): arrays([np.nan])}
    cells, effects = tabulate(scored)
    assert [(c.congruent, c.trials, c.to_target) for c in cells] == [(True, 3, 3), (False, 3, 2)]
    (e,) = effects
    assert e.pairs == 2 and e.median == pytest.approx(55)  # differences 50 and 60


def test_the_readout_counts_what_the_networks_said_before_and_during_the_cue():
    c = Condition("against", 100, True, right=False)  # finger to the left, the hand moving right
    r = Readout()
    said = {0.4: (None, None), 0.5: (LEFT, None), 0.5333: (LEFT, RIGHT), 0.5667: (RIGHT, LEFT), 0.6: (LEFT, LEFT)}
    for seq, (t, (edge, flow)) in enumerate(said.items()):
        r.add(PointingEstimate(stamp=Stamp(seq=seq, sim_time_s=t, trial=0), gesture=edge is not None,
                               edge_angle_rad=edge, flow_angle_rad=flow))
    got = r.summary(c)
    assert got["fixation"] == {"frames": 1, "edge": 0, "flow": 0, "edge_on_cued_side": 0, "flow_on_motion_side": 0}
    assert got["cue"] == {"frames": 3, "edge": 3, "flow": 2, "edge_on_cued_side": 2, "flow_on_motion_side": 1}
    text = readout_table([{"kind": "against", "soa_ms": 100, "gesture_nets": got}])
    assert "against" in text and "100 % (  2 of   3)" in text


def test_the_cueing_task_runs_the_cueing_model_unless_told_otherwise():
    """`deixis experiment --task cueing`: the fields run models/cueing.toml on the paper's live protocol file;
    --model or --set fields.model names another; --age is the fields' variant."""
    import argparse

    from deixis_lab.cueing.cli import _config
    from deixis_lab.cueing.pipeline import FIELDS

    def cfg(**kw):
        base = {"set": [], "age": None, "model": None, "out": None, "trials": 4, "seed": 0, "viewer": "off"}
        return _config(argparse.Namespace(**{**base, **kw}))

    assert FIELDS == {"model": "cueing", "protocol_file": "paper"}
    assert cfg().settings["fields"] == FIELDS
    assert cfg(age="7").settings["fields"] == {**FIELDS, "variant": "7"}
    assert cfg(model="paper").settings["fields"]["model"] == "paper"
    assert cfg(set=["fields.model=iowa"]).settings["fields"]["model"] == "iowa"
