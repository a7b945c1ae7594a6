"""`deixis bench features` runs and reports its figures (speed itself is printed, never asserted)."""

from __future__ import annotations

from deixis_lab.benches.features import bench, synthetic_frames


def test_bench_reports_each_stage() -> None:
    out = bench(["--frames", "4", "--repeat", "1", "--no-robot-sim"])
    syn = out["synthetic"]
    for stage in ("perception", "edges", "flow", "match_all_49"):
        assert syn[stage]["median_ms"] > 0
    assert syn["textured_blocks_mean"] == 49  # the worst case: every block is matched
    assert syn["edges_plus_flow_median_ms"] == round(syn["edges"]["median_ms"] + syn["flow"]["median_ms"], 4)
    assert out["robot_sim"].startswith("skipped")


def test_synthetic_frames_are_seeded() -> None:
    a, b = synthetic_frames(3, 320, 240, seed=5), synthetic_frames(3, 320, 240, seed=5)
    assert all((x == y).all() for x, y in zip(a, b, strict=True))
    assert a[0].shape == (240, 320, 3)
