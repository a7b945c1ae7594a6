"""`deixis bench sim`: frames per second of the full scene, physics + render, at 320x240 and 640x480.

Why a bench and not a test: speed depends on the machine and on who else uses it; the goal (>= 60 fps at
320x240 on one core) is reported, never asserted. "One core" means Mesa's llvmpipe rasteriser limited to one
thread (LP_NUM_THREADS=1, set here before the first GL context unless --threads says otherwise); physics is
single-threaded anyway. Each size runs a whole congruent gesture (the arm moves, a saccade happens) so every
part of a frame's work is in the figure.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from typing import Any

from deixis_robot_sim.scenario import (
    BUILTIN,  # pure data, no MuJoCo: LP_NUM_THREADS is still set before the first GL context
)
from deixis_runtime.frames import pixel_size


def _parse(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="deixis bench sim", description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=120, help="frames per size (default 120)")
    p.add_argument("--sizes", default="320x240,640x480", help="WxH list (default 320x240,640x480)")
    p.add_argument("--scenario", default="congruent",
                   help=f"a built-in scenario ({', '.join(BUILTIN)}) or a TOML file (default congruent)")
    p.add_argument("--threads", type=int, default=1, help="llvmpipe render threads (default 1: one core)")
    p.add_argument("--msaa", type=int, default=0, help="offscreen multisamples (default 0, as Simulation)")
    p.add_argument("--fps", type=float, default=30.0, help="sim frame rate (default 30)")
    args = p.parse_args(argv)
    if args.frames < 2 or args.threads < 1 or args.msaa < 0:
        p.error("--frames must be >= 2, --threads >= 1, --msaa >= 0")
    return args


def _size(text: str) -> tuple[int, int]:
    try:
        return pixel_size(text)
    except ValueError as e:
        raise SystemExit(f"deixis bench sim: {e}") from None


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def bench(argv: list[str]) -> dict[str, Any]:
    """Run the bench; return the figures (the CLI prints them, `--json` included)."""
    args = _parse(argv)
    os.environ["LP_NUM_THREADS"] = str(args.threads)
    from deixis_robot_sim.simulation import Simulation

    out: dict[str, Any] = {"scenario": args.scenario, "frames": args.frames, "render_threads": args.threads,
                           "msaa": args.msaa, "mujoco_gl": os.environ["MUJOCO_GL"], "goal_fps_320x240": 60}
    for text in args.sizes.split(","):
        w, h = _size(text)
        sim = Simulation(args.scenario, w, h, msaa_samples=args.msaa)
        sim.render()  # the GL context and first frame are set-up, not steady state
        frame_ms, physics_ms, render_ms = [], [], []
        for n in range(args.frames):
            t0 = time.perf_counter()
            sim.advance(1.0 / args.fps)
            t1 = time.perf_counter()
            sim.render()
            t2 = time.perf_counter()
            if n == args.frames // 3:
                sim.command_saccade(sim.truth()["ball_angle_rad"])
            physics_ms.append((t1 - t0) * 1e3)
            render_ms.append((t2 - t1) * 1e3)
            frame_ms.append((t2 - t0) * 1e3)
        sim.close()
        total_s = sum(frame_ms) / 1e3
        out[f"{w}x{h}"] = {
            "fps": round(args.frames / total_s, 1),
            "frame_ms_p50": round(statistics.median(frame_ms), 2),
            "frame_ms_p95": round(_pct(frame_ms, 0.95), 2),
            "physics_ms_p50": round(statistics.median(physics_ms), 3),
            "render_ms_p50": round(statistics.median(render_ms), 2),
        }
    if "320x240" in out:
        out["meets_goal_320x240"] = out["320x240"]["fps"] >= 60
    return out
