"""The front end through the real services on a loopback router: robot_sim -> features -> gesture_nets.

The paper's scenarios: with a congruent gesture the edge-NN's angle follows the truth while the hand holds;
with the object alone nobody points, so the pointing field gets no input.
"""

import numpy as np
import pytest

from deixis_features.service import FeaturesService
from deixis_gesture_nets.service import GestureNetsService
from deixis_proto import EDGES, POINTING, TRUTH
from deixis_robot_sim.service import RobotSimService
from deixis_runtime.testing import Recorder, loopback, running, wait_for

pytestmark = pytest.mark.contract  # the services on a loopback router, through this module's helpers

FRAMES = 60


def run_scenario(scenario: str) -> tuple[dict, dict, int]:
    with loopback() as net:
        rec = Recorder(net.bus("rec-pointing"), POINTING)
        truth = Recorder(net.bus("rec-truth"), TRUTH)
        edges = Recorder(net.bus("rec-edges"), EDGES)
        with running(GestureNetsService, net.bus("gesture_nets")), running(FeaturesService, net.bus("features")):
            with running(RobotSimService, net.bus("robot_sim"), scenario=scenario, max_frames=FRAMES, trials=1,
                         frame_rate_hz=30.0):
                truth.wait(FRAMES, timeout_s=30)
            # robot_sim has stopped; features may still be on its last frame (it skips to the newest, so the
            # count of edges is not known ahead): settled once no new edges came between two polls and
            # gesture_nets answered every one
            seen = [-1]

            def settled() -> bool:
                n, last = len(edges.messages), seen[0]
                seen[0] = n
                return n == last and len(rec.messages) >= n > 0

            wait_for(settled, 20, interval_s=0.5, what="an answer per frame, the stages idle")
    by_seq = {m.stamp.seq: m for m in rec.messages}
    assert len(by_seq) == len(rec.messages)  # never two answers to one frame
    return by_seq, {m.stamp.seq: m for m in truth.messages}, len(edges.messages)


@pytest.mark.parametrize("scenario", ["congruent"])
def test_congruent_pointing_is_read_while_the_hand_holds(scenario) -> None:
    pointing, truth, n_edges = run_scenario(scenario)
    assert len(pointing) == n_edges
    hold = [s for s, t in truth.items() if t.phase == "hold" and s in pointing]
    assert len(hold) >= 10
    said = [pointing[s] for s in hold if pointing[s].gesture]
    assert len(said) >= 0.8 * len(hold)
    err = [abs(np.degrees(p.edge_angle_rad - truth[p.stamp.seq].pointed_angle_rad)) for p in said]
    assert np.median(err) < 15.0, err


def test_object_scenario_gives_the_pointing_field_no_input() -> None:
    pointing, truth, n_edges = run_scenario("object")
    assert len(pointing) == n_edges > 0
    assert all(t.phase == "none" for t in truth.values())
    assert not any(p.gesture for p in pointing.values())
