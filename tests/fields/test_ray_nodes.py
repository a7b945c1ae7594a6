"""Two Ray nodes for real: a head and a worker in two network namespaces joined by a veth pair (tests/support/
ray_nodes.py), a sweep driven from the head's host across both, equal to the sweep run here, and both nodes did
some of its chunks. Slow (two Ray starts, ~40 s on these cores); skipped without root."""

import json
import subprocess
import sys

import numpy as np
import pytest
from ray_nodes import RayNodes, available

from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup
from deixis_lab.fields.sweep import sweep, to_json

pytestmark = [pytest.mark.slow, pytest.mark.system]

OBJECTS, POINTINGS = "-2*pi/3,-pi/3", "none,-pi/6"


def test_a_sweep_across_two_nodes_is_the_local_sweep(tmp_path):
    pytest.importorskip("ray", reason="ray: the lab extra (scripts/setup.sh installs it)")
    reason = available()
    if reason:
        pytest.skip(reason)
    setup = TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=3, batch=500)
    local = json.loads(json.dumps(to_json(sweep(setup, [-2 * np.pi / 3, -np.pi / 3], [None, -np.pi / 6], 6))))
    with RayNodes(log_dir=tmp_path) as nodes:
        nodes.add_worker()
        argv = [sys.executable, "-m", "deixis_runtime.cli", "fields", "sweep", f"--objects={OBJECTS}",
                f"--pointing={POINTINGS}", "--trials", "6", "--seed", "3", "--chunk", "2", "--json",
                "--no-progress", "--ray", nodes.address, "--stream", str(tmp_path / "sweep.jsonl")]
        r = subprocess.run(nodes.argv(nodes.a, argv), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout)
    assert out["cells"] == local
    ran = out["executor"]
    assert ran["nodes"] == 2 and ran["cpus"] == 2, ran
    assert set(ran["tasks_by_node"]) == {nodes.addr_a, nodes.addr_b}, ran  # both hosts ran chunks
    assert sum(ran["tasks_by_node"].values()) == 12
