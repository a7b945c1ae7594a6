"""The whole pipeline in the test's process: every service's real shell in a thread on a loopback router, driven
by the experiment's runner, as `deixis experiment` drives processes. One copy for every test that needs a run."""

from __future__ import annotations

from typing import Any

from deixis_experiment.launcher import ThreadLauncher
from deixis_experiment.runner import ExperimentConfig, Run
from deixis_runtime.testing import loopback


def run_scenarios(**config: Any) -> dict[str, dict]:
    """Each of `config`'s scenarios run in order (ExperimentConfig's fields; viewer off unless given): its result."""
    with loopback() as net:
        launcher = ThreadLauncher(net)
        cfg = ExperimentConfig(**{"viewer": "off", **config})
        try:
            run = Run(cfg, launcher, net.bus("experiment"))
            run.start_stages()
            return {name: run.scenario(name) for name in cfg.scenarios}
        finally:
            launcher.stop_all()
