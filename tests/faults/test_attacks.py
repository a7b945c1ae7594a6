"""`deixis bench attacks` end to end: every attack of the outside tester holds on a whole `deixis up`.

Slow tier (about 90 s): each attack is also a default-tier test where it was closed (tests/security,
tests/viewer, tests/runtime/test_orphans.py, tests/faults/test_faults.py's fuzz); this runs them as the bench
does, from a plain client, so the bench that writes docs/results/outside-checks.md stays runnable."""

from __future__ import annotations

import pytest

from deixis_lab.attacks.bench import bench


@pytest.mark.slow
def test_every_attack_holds_on_a_live_system():
    out = bench([])
    assert out["held"] == {"forged_stamp": True, "crash_payloads": True, "viewer_doors": True,
                           "supervisor_sigkill": True}, out["run"]
