"""Ready before trials: robot_sim's first trial waits for the ready tokens of the stages that answer its
frames (its `stages`, which `deixis up` names), over the in-process bus; or runs without them, saying so, once
`wait_for_stages_s` has passed."""

from __future__ import annotations

import logging

import pytest

from deixis_proto import CAMERA, alive_key, ready_key
from deixis_robot_sim.service import RobotSimConfig, RobotSimService
from deixis_runtime import ConfigError
from deixis_runtime.config import load_config
from deixis_runtime.testing import Recorder, loopback, running, wait_for


def test_no_trial_starts_before_the_stages_tokens_are_there():
    with loopback() as net:
        frames = Recorder(net.bus("probe"), CAMERA)
        tokens = []
        with running(RobotSimService, net.bus("robot_sim"), max_frames=3, trials=1,
                     stages=("perception", "features"), wait_for_stages_s=600.0) as svc:
            wait_for(lambda: svc.waiting_for == ["perception", "features"], 30, what="robot_sim waiting for both")
            perception, features = net.bus("perception").session, net.bus("features").session
            tokens.append(perception.liveliness().declare_token(ready_key("perception")))
            tokens.append(features.liveliness().declare_token(alive_key("features")))  # alive is not ready
            wait_for(lambda: svc.waiting_for == ["features"], 30, what="robot_sim seeing perception ready")
            assert frames.messages == [] and svc.info()["waiting_for_stages"] == ["features"]
            tokens.append(features.liveliness().declare_token(ready_key("features")))
            wait_for(lambda: not svc._thread or not svc._thread.is_alive(), 60, what="the trial")
            assert svc.waiting_for == [] and svc.without == []
        assert not svc.failed
    # nothing was sent while it waited (above); after it, the trial's frames (camera frames are newest-only, so
    # under load one may be dropped on the way: which ones arrive is not the point)
    assert frames.messages and {m.stamp.trial for m in frames.messages} == {0}


def test_it_runs_without_a_stage_that_never_comes_and_says_so(caplog):
    caplog.set_level(logging.INFO, logger="deixis")
    with loopback() as net:
        frames = Recorder(net.bus("probe"), CAMERA)
        with running(RobotSimService, net.bus("robot_sim"), max_frames=3, trials=1, stages=("gesture_nets",),
                     wait_for_stages_s=0.5) as svc:
            wait_for(lambda: any(m.stamp.seq == 2 for m in frames.messages), 30, what="the trial's frames")
            assert svc.info()["ran_without_stages"] == ["gesture_nets"]
    said = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("runs without gesture_nets" in m for m in said), said


def test_no_stages_no_wait_and_the_settings_are_checked():
    cfg = load_config(RobotSimConfig, [], "robot_sim", env={})
    assert cfg.stages == () and cfg.wait_for_stages_s > 60  # generous; deixis up names the stages
    given = load_config(RobotSimConfig, ["--stages", "perception,fields", "--wait-for-stages-s", "0"], "robot_sim",
                        env={})
    assert given.stages == ("perception", "fields") and given.wait_for_stages_s == 0
    for bad in (["--wait-for-stages-s", "-1"], ["--stages", "camera/left"]):  # a key, not a service
        with pytest.raises(ConfigError):
            load_config(RobotSimConfig, bad, "robot_sim", env={})


def test_deixis_up_names_the_stages_it_starts(monkeypatch):
    """`deixis up` hands robot_sim the frame-answering stages among those it starts, and only those."""
    from deixis_runtime import cli, supervisor

    calls = []
    monkeypatch.setattr(supervisor, "up", lambda services, *a, **kw: calls.append((services, kw)) or 0)
    assert cli.main(["up", "--no-router", "--services", "robot_sim,perception,fields,viewer"]) == 0
    assert cli.main(["up", "--no-router", "--services", "perception,features"]) == 0
    assert calls[0][1]["extra"] == {"robot_sim": ["--stages", "perception,fields"]}
    assert calls[1][1]["extra"] == {}


def test_on_the_secured_bus_only_robot_sim_may_ask_for_the_stages_tokens():
    from deixis_runtime.access import _ingress

    assert "deixis/alive/*" in _ingress("robot_sim", "deixis")["liveliness_query"]
    assert "deixis/ready/*" in _ingress("robot_sim", "deixis")["liveliness_query"]  # what the first trial waits for
    for other in ("perception", "features", "gesture_nets", "fields", "viewer"):
        assert "deixis/alive/*" not in _ingress(other, "deixis")["liveliness_query"], other
        assert "deixis/ready/*" not in _ingress(other, "deixis")["liveliness_query"], other
