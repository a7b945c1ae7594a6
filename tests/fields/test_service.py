"""The fields service on a real loopback Zenoh router: lock-step frames in, saccade, activations, acks out."""

import json
import math

import pytest

from deixis_fields.service.record import replay
from deixis_fields.service.service import FieldsService
from deixis_proto import (
    ACK,
    ACTIVATION,
    OBJECTS,
    POINTING,
    SACCADE,
    DetectedObject,
    Objects,
    PointingEstimate,
    Stamp,
    params_key,
)
from deixis_runtime.testing import Recorder, loopback, running, wait_for

BALL = -2 * math.pi / 3


def frame(seq, pointing=True, trial=0):
    stamp = Stamp(seq=seq, sim_time_s=seq / 30, trial=trial)
    objects = Objects(stamp=stamp, objects=[DetectedObject("ball", BALL, (100.0, 200.0), 300.0)])
    if pointing and seq >= 3:
        point = PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=BALL, edge_strength=1.0,
                                 flow_angle_rad=BALL if seq < 15 else None, flow_strength=1.0)
    else:
        point = PointingEstimate(stamp=stamp, gesture=False)
    return objects, point


def drive(net, frames, pointing=True, first=0, send_pointing=True, trial=0, bus=None):
    bus = bus or net.bus("driver")
    acks = Recorder(bus, ACK)
    obj_pub, pt_pub = bus.publisher(OBJECTS), bus.publisher(POINTING)
    wait_for(lambda: obj_pub.matched and pt_pub.matched, 5, what="fields subscribed")
    for seq in range(first, first + frames):
        objects, point = frame(seq, pointing, trial)
        n = len(acks.messages)
        obj_pub.put(objects)
        if send_pointing:
            pt_pub.put(point)
        acks.wait(n + 1, timeout_s=10)  # lock-step: the next frame only after the ack
    return acks


def test_lockstep_congruent_trial_saccades_to_the_ball_and_replays_identically(tmp_path):
    record = tmp_path / "inputs.json"
    with loopback() as net, running(FieldsService, net.bus("fields"), seed=5, record_path=str(record)):
        watch = net.bus("watch")
        saccades, acts = Recorder(watch, SACCADE), Recorder(watch, ACTIVATION)
        acks = drive(net, 30)
        sacc = saccades.wait(1, timeout_s=5)[0]
        assert [a.model_step for a in acks.messages] == [round(k / 30 * 1000) for k in range(30)]
        assert all(a.stamp.seq == k and a.service == "fields" for k, a in enumerate(acks.messages))
        assert abs(sacc.angle_rad - BALL) < 0.2
        assert sacc.onset_step <= sacc.stamp.sim_time_s * 1000 + 0.5
        # activations are newest-only (Zenoh may drop one under load): most frames' snapshots, in order
        wait_for(lambda: len(acts.messages) >= 27 and acts.messages[-1].stamp.seq >= 27, 5, what="activations")
        seqs = [a.stamp.seq for a in acts.messages]
        assert seqs == sorted(set(seqs)), seqs
        assert acts.messages[-1].samples == 301 and set(acts.messages[-1].fields) >= {"p", "ptr", "a", "s"}
    events, _, data = replay(record)
    assert data["seed"] == 5 and events[0].onset == sacc.onset_step
    assert data["noise_method"] == "convolved"  # the record names the noise its seed was drawn with
    assert events[0].landing == pytest.approx(sacc.angle_rad)


def test_a_missing_input_times_out_and_the_object_scenario_goes_on():
    with loopback() as net, running(FieldsService, net.bus("fields"), input_timeout_s=0.1) as svc:
        acks = drive(net, 5, send_pointing=False)
        assert [a.model_step for a in acks.messages] == [0, 33, 67, 100, 133]
        assert svc.timeouts == 5


def test_a_new_trial_id_starts_a_new_trial_and_an_old_one_is_counted():
    with loopback() as net, running(FieldsService, net.bus("fields")) as svc:
        # one session publishes all of it: fields follows one publisher per key, and a frame from another
        # session while this one is live is counted as foreign, not as a stale trial (runtime/sources.py)
        bus = net.bus("driver")
        drive(net, 4, bus=bus)
        acks = drive(net, 2, first=0, trial=1, bus=bus)
        assert [a.model_step for a in acks.messages] == [0, 33]
        assert [a.stamp.trial for a in acks.messages] == [1, 1]
        assert svc.driver.trial_no == 1
        pub = bus.publisher(OBJECTS)
        wait_for(lambda: pub.matched, 5, what="fields subscribed")
        pub.put(frame(9, trial=0)[0])
        wait_for(lambda: svc.info()["stale_trial"] == 1, 5, what="the stale input counted")


def test_params_get_and_set_over_the_bus(capsys):
    from deixis_runtime.cli import main

    with loopback() as net, running(FieldsService, net.bus("fields")) as svc:
        bus = net.bus("client")
        key = params_key("fields")
        reply = wait_for(lambda: bus.query(key, {}), 5)[0]
        assert reply["params"]["model"] == "paper" and "c_pa" in reply["params"] and "c_pa" in reply["live"]
        assert main(["fields", "params", "set", "c_pa", "3.25", "--connect", net.endpoint]) == 0
        assert svc.driver.params()["c_pa"] == 3.25
        out = json.loads(capsys.readouterr().out)
        assert out["changed"] == {"c_pa": 3.25}
        assert main(["fields", "params", "set", "no_such", "1", "--connect", net.endpoint]) == 1
        assert "no_such" in capsys.readouterr().out
        assert main(["fields", "params", "get", "--connect", net.endpoint]) == 0
        assert json.loads(capsys.readouterr().out)["params"]["c_pa"] == 3.25


def test_a_bad_model_is_a_config_error_naming_it():
    from deixis_fields.service.service import FieldsConfig

    with pytest.raises(ValueError, match="unknown variant"):
        FieldsConfig(model="iowa", variant="12")
    assert FieldsService.main(["--model", "no_such_model"]) == 2


def test_the_iowa_model_runs_in_the_service_too():
    with loopback() as net, running(FieldsService, net.bus("fields"), model="iowa", variant="5") as svc:
        drive(net, 3)
        assert svc.driver.trial.model.variant == "5" and svc.driver.trial.step == 67
