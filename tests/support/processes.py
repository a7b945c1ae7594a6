"""Stopping the processes a test or a measurement started: what every multi-process harness here needs once."""

from __future__ import annotations

import subprocess


def stop_all(procs: list[subprocess.Popen], wait_s: float) -> None:
    """SIGTERM each still running (the last started first), then wait for each, SIGKILL what outlives `wait_s`."""
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(wait_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
