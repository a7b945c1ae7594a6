"""`deixis bench features`: per-frame cost of perception, edges and flow at 320x240 on one core.

Two kinds of frames, made before timing: `synthetic`, the worst case, a fine texture everywhere with a textured
arm sweeping across it, so that all 49 receptive fields are textured and every one is block-matched; and
`robot_sim`, the congruent pointing scenario as robot_sim renders it (skipped with a note when robot_sim or its
renderer is not there). OpenCV is held to one thread. Each figure is the median (and p95) over frames of one
call as the service makes it: `detect_objects`, `edge_features`, `FlowTracker.update`. `match_all_49` times
the 49 `cv2.matchTemplate` calls alone on the same frames; the flow matches only the textured blocks
(`textured_blocks_mean`), so with all 49 textured that is what bounds it.

Why in experiment/ and not in features: it renders with robot_sim and times perception beside the features, so
it spans services, like the other benches that run several of them together.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from deixis_features.edges import edge_features
from deixis_features.flow import FlowTracker, grey_crop
from deixis_features.params import FeatureParams

GOAL_MS = 3.0


def synthetic_frames(n: int, width: int, height: int, seed: int) -> list[np.ndarray]:
    """A textured wall and a textured bar that sweeps 4 px per frame across the fovea, plus a blue disc."""
    rng = np.random.default_rng(seed)
    wall = cv2.GaussianBlur((rng.random((height, width)) * 255).astype(np.uint8), (0, 0), 1.5)
    arm = cv2.GaussianBlur((rng.random((60, 400)) * 255).astype(np.uint8), (0, 0), 1.0)
    out = []
    for i in range(n):
        img = np.repeat(wall[:, :, None], 3, axis=2)
        x = (4 * i) % (width + 200) - 200
        y0 = height // 2 - 30
        xs, xe = max(x, 0), min(x + 400, width)
        if xe > xs:
            img[y0:y0 + 60, xs:xe] = arm[:, xs - x:xe - x, None]
        cv2.circle(img, (width // 4, height - 40), 10, (20, 40, 210), -1)
        img += rng.integers(0, 3, img.shape, dtype=np.uint8)  # sensor noise
        out.append(img)
    return out


def robot_sim_frames(n: int, width: int, height: int, seed: int) -> list[np.ndarray] | str:
    """Frames of robot_sim's congruent scenario, or the reason they cannot be made here."""
    try:
        from deixis_robot_sim.simulation import Simulation
    except ImportError as e:
        return f"robot_sim not available: {e}"
    try:
        sim = Simulation("congruent", width, height, seed=seed)
        frames = []
        for _ in range(n):
            frames.append(sim.render())
            sim.advance(1 / 30)
        sim.close()
        return frames
    except Exception as e:  # no GL here: report it, do not fail the other figures
        return f"robot_sim could not render: {e}"


def _time(fn: Callable[[int, np.ndarray], Any], frames: list[np.ndarray], repeat: int,
          skip_first: bool = False) -> dict[str, float]:
    """Per-call milliseconds of fn(index, frame) over `repeat` passes; `skip_first` leaves frame 0 out of the
    figures (the flow's first frame has no previous one and costs only its grey crop)."""
    ms = []
    for _ in range(repeat):
        for i, f in enumerate(frames):
            t = time.perf_counter()
            fn(i, f)
            if i or not skip_first:
                ms.append((time.perf_counter() - t) * 1e3)
    a = np.asarray(ms)
    return {"median_ms": round(float(np.median(a)), 4), "p95_ms": round(float(np.percentile(a, 95)), 4),
            "mean_ms": round(float(a.mean()), 4)}


def _match_only(frames: list[np.ndarray], p: FeatureParams) -> Callable[[int, np.ndarray], None]:
    greys = [grey_crop(f, p) for f in frames]
    R, s, g = p.search_radius_px, p.rf_px, p.grid
    result = np.empty((2 * R + 1, 2 * R + 1), np.float32)

    def run(i: int, _f: np.ndarray) -> None:
        prev, cur = greys[i - 1], greys[i]
        for r in range(g):
            for c in range(g):
                tpl = prev[R + r * s:R + (r + 1) * s, R + c * s:R + (c + 1) * s]
                cv2.matchTemplate(cur[r * s:r * s + s + 2 * R, c * s:c * s + s + 2 * R], tpl,
                                  cv2.TM_CCOEFF_NORMED, result=result)
    return run


def measure(frames: list[np.ndarray], repeat: int) -> dict[str, Any]:
    from deixis_perception import detect_objects  # the perception core, timed on the same frames

    p = FeatureParams()
    tracker = FlowTracker(p)
    textured: list[int] = []
    R, g, s = p.search_radius_px, p.grid, p.rf_px
    blocks = [grey_crop(f, p)[R:R + p.fovea_px, R:R + p.fovea_px].reshape(g, s, g, s) / 255.0 for f in frames]
    matched = [int(np.count_nonzero(b.var(axis=(1, 3)) >= p.texture_min_var)) for b in blocks]

    def flow(i: int, f: np.ndarray) -> None:
        tracker.update(f, i)
        if tracker.last_displacements is not None:
            textured.append(int(np.count_nonzero(np.abs(tracker.last_displacements).sum(axis=1))))

    def flow_step(i: int, f: np.ndarray) -> None:
        if i == 0:
            tracker.reset()
        flow(i, f)

    res: dict[str, Any] = {
        "perception": _time(lambda _i, f: detect_objects(f), frames, repeat),
        "edges": _time(lambda _i, f: edge_features(f, p), frames, repeat),
        "flow": _time(flow_step, frames, repeat, skip_first=True),
        "match_all_49": _time(_match_only(frames, p), frames, repeat, skip_first=True),
    }
    both = res["edges"]["median_ms"] + res["flow"]["median_ms"]
    res["edges_plus_flow_median_ms"] = round(both, 4)
    res["meets_goal_3ms"] = both <= GOAL_MS
    res["textured_blocks_mean"] = round(float(np.mean(matched)), 2)  # the blocks the flow block-matches
    res["moving_blocks_mean"] = round(float(np.mean(textured)), 2) if textured else 0.0
    return res


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench features", description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60, help="frames per kind")
    ap.add_argument("--repeat", type=int, default=3, help="passes over the frames")
    ap.add_argument("--width", type=int, default=320, help="frame width in pixels")
    ap.add_argument("--height", type=int, default=240, help="frame height in pixels")
    ap.add_argument("--seed", type=int, default=0, help="seed of the synthetic frames and of robot_sim's scene")
    ap.add_argument("--no-robot-sim", action="store_true", help="synthetic frames only")
    args = ap.parse_args(argv)
    if args.frames < 2 or args.repeat < 1:
        ap.error("--frames must be >= 2 and --repeat >= 1")
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        out: dict[str, Any] = {"width": args.width, "height": args.height, "frames": args.frames,
                               "repeat": args.repeat, "opencv_threads": 1, "goal_edges_plus_flow_ms": GOAL_MS}
        out["synthetic"] = measure(synthetic_frames(args.frames, args.width, args.height, args.seed),
                                   args.repeat)
        sim = "skipped (--no-robot-sim)" if args.no_robot_sim else robot_sim_frames(
            args.frames, args.width, args.height, args.seed)
        out["robot_sim"] = sim if isinstance(sim, str) else measure(sim, args.repeat)
        out["bound"] = ("flow: 49 cv2.matchTemplate calls (24x24 block in a (24+2R)^2 window, NCC); "
                        "edges: blur+Sobel+Canny on the 168 px fovea only")
        return out
    finally:
        cv2.setNumThreads(threads)
