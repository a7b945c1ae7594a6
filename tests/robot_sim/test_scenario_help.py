"""`deixis service robot_sim --help` names every shipped scenario: a user must not guess that two_objects exists."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import deixis_robot_sim
from deixis_robot_sim.scenario import BUILTIN, load_scenario


def test_service_help_lists_every_shipped_scenario_file():
    shipped = sorted(p.stem for p in (Path(deixis_robot_sim.__file__).parent / "assets").glob("*.toml"))
    assert "two_objects" in shipped and sorted(BUILTIN) == shipped
    r = subprocess.run([sys.executable, "-m", "deixis_runtime.cli", "service", "robot_sim", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())  # argparse wraps the help
    assert f"a built-in scenario ({', '.join(BUILTIN)})" in text
    for name in BUILTIN:  # and each one it names loads
        assert load_scenario(name).name == name
