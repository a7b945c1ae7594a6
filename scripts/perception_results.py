"""How often does perception, told no colours, report what is not an object? Run by hand; writes
docs/results/perception.md.

Why this measurement: by default perception takes every compact blob of saturated colour for an object
(deixis_perception.hues), and robot_sim's person wears a saturated red shirt and sleeves beside skin and a
wooden table. A false object would be seen by the fields as a place to look. So every frame of whole trials of
robot_sim's scenes (object, congruent, incongruent, two_objects, cueing) is rendered by the real simulation,
with the eyes making a saccade to the ball half-way through (the view moves, as it does live), and every
reported object is matched against the scene's truth (Simulation.in_view: the balls, the fixation mark, any
clutter; matched when the centroid lies within the object's image radius of its projected centre). Counted:
false detections (a report that is none of them: the shirt, a sleeve, the skin, the table) and misses (an
object in view that nothing matches; a ball behind the hand is one). The same trials are run with randomised
actors (randomize.sample_actor: sleeve and shirt of any hue but the ball's, skin tones, short sleeves), and the
frames of the paper's scenes are recorded into an MJPG .avi and read back through the camera service's
VideoSource, as a swapped-in camera's video would come (JPEG's chroma blur on every colour edge).

    MUJOCO_GL=egl .venv/bin/python scripts/perception_results.py   # prints the table, rewrites the file
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from deixis_camera.source import VideoSource
from deixis_gesture_lab.randomize import sample_actor
from deixis_lab.provenance import machine
from deixis_perception import HUE_CLASSES, PerceptionParams, detect_objects
from deixis_perception.detector import clean
from deixis_perception.hues import hue_classes, judge_blobs
from deixis_robot_sim.scenario import Scenario, load_scenario
from deixis_robot_sim.simulation import Simulation

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "perception.md"
SCENES = ("object", "congruent", "incongruent", "two_objects", "cueing")
FPS = 30.0
W, H = 320, 240


@dataclasses.dataclass
class Tally:
    """Counts over a set of frames."""

    frames: int = 0
    in_view: int = 0  # object-frames: an object of the scene in view in a frame
    reported: int = 0
    false: int = 0
    missed: int = 0
    false_names: Counter[str] = dataclasses.field(default_factory=Counter)
    false_frames: list[str] = dataclasses.field(default_factory=list)
    turned_down: Counter[str] = dataclasses.field(default_factory=Counter)  # "red: edge" -> blob-frames

    def add(self, other: Tally) -> None:
        for f in ("frames", "in_view", "reported", "false", "missed"):
            setattr(self, f, getattr(self, f) + getattr(other, f))
        self.false_names.update(other.false_names)
        self.turned_down.update(other.turned_down)
        self.false_frames += other.false_frames


def judge(tally: Tally, where: str, seen: list[Any], truth: list[dict[str, Any]]) -> None:
    """Match one frame's reports against its truth (see the module docstring)."""
    def near(o: Any, t: dict[str, Any]) -> bool:
        return math.dist(o.px, t["px"]) <= max(3.0, t["radius_px"])

    tally.frames += 1
    tally.in_view += len(truth)
    tally.reported += len(seen)
    for o in seen:
        if not any(near(o, t) for t in truth):
            tally.false += 1
            tally.false_names[o.name] += 1
            tally.false_frames.append(f"{where} {o.name} at ({o.px[0]:.0f}, {o.px[1]:.0f}), {o.area_px:.0f} px")
    tally.missed += sum(not any(near(o, t) for o in seen) for t in truth)


def turned_down(tally: Tally, img: np.ndarray, p: PerceptionParams) -> None:
    """Count the saturated blobs the shape rule turned down in a frame, by hue class and reason (specks aside):
    what perception had to tell from objects."""
    classes = hue_classes(cv2.cvtColor(img, cv2.COLOR_RGB2HSV), p.shape)
    for k, (name, _, _) in enumerate(HUE_CLASSES, 1):
        raw = (classes == k).astype(np.uint8) * 255
        if raw.any():
            for *_, why in judge_blobs(clean(raw, p), p.shape, p.min_area_px):
                if why not in (None, "small"):
                    tally.turned_down[f"{name} {why}"] += 1


def trial(scn: Scenario, seed: int, params: PerceptionParams, label: str,
          video: cv2.VideoWriter | None = None) -> tuple[Tally, list[list[dict[str, Any]]]]:
    """One whole trial at FPS, a saccade to the ball half-way; the tally and every frame's truth."""
    sim = Simulation(scn, W, H, seed=seed)
    tally, truths = Tally(), []
    try:
        n = round(scn.duration_s * FPS)
        for k in range(n):
            img, truth = sim.render(), sim.in_view()
            judge(tally, f"{label} frame {k}", detect_objects(img, params), truth)
            turned_down(tally, img, params)
            truths.append(truth)
            if video is not None:
                video.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            if k == n // 2:
                sim.command_saccade(float(sim.truth()["ball_angle_rad"]))
            sim.advance(1.0 / FPS)
    finally:
        sim.close()
    return tally, truths


def commit() -> str:
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False).stdout.strip()
    dirty = git("status", "--porcelain", "--", "services/perception", "services/robot_sim", "scripts")
    return git("rev-parse", "--short", "HEAD") + (" plus uncommitted perception/robot_sim changes" if dirty else "")


def row(name: str, t: Tally) -> str:
    what = ", ".join(f"{n} {c}" for n, c in t.false_names.most_common()) or "-"
    down = ", ".join(f"{n} {c}" for n, c in t.turned_down.most_common()) or "-"
    return (f"| {name} | {t.frames} | {t.in_view} | {t.reported} | {t.false} ({what}) | "
            f"{100.0 * t.false / max(1, t.frames):.2f} % | {t.missed} | {down} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="trials per scene (seeds 0..N-1, sensor noise sigma 2)")
    ap.add_argument("--actors", type=int, default=10, help="randomised actors, each in congruent and incongruent")
    ap.add_argument("--out", type=Path, default=OUT, help="the results file to write")
    args = ap.parse_args()
    started = time.monotonic()
    hue = PerceptionParams()  # the default: no colours named
    rows: list[tuple[str, Tally]] = []
    total = Tally()
    with tempfile.TemporaryDirectory() as tmp:
        avi = Path(tmp) / "scenes.avi"
        video = cv2.VideoWriter(str(avi), cv2.VideoWriter.fourcc(*"MJPG"), FPS, (W, H))
        if not video.isOpened():
            print("OpenCV cannot write MJPG/avi here", file=sys.stderr)
            return 1
        recorded: list[list[dict[str, Any]]] = []
        for name in SCENES:
            t = Tally()
            for seed in range(args.seeds):
                scn = load_scenario(name).replace(camera_noise_sigma=0.0 if seed == 0 else 2.0)
                got, truths = trial(scn, seed, hue, f"{name} seed {seed}", video if seed == 0 else None)
                t.add(got)
                if seed == 0:
                    recorded += truths
            rows.append((name, t))
            total.add(t)
            print(row(name, t), flush=True)
        video.release()
        rows.append(("all five scenes", total))
        actors = Tally()
        rng = np.random.default_rng(29)
        for i in range(args.actors):
            actor = sample_actor(rng, f"random{i}")
            for name in ("congruent", "incongruent"):
                scn = dataclasses.replace(load_scenario(name).replace(camera_noise_sigma=2.0), actor=actor)
                actors.add(trial(scn, i, hue, f"{name} actor {i} (sleeve {actor.sleeve_rgb}, shirt "
                                 f"{actor.shirt_rgb})")[0])
        rows.append((f"{args.actors} randomised actors x congruent, incongruent", actors))
        print(row(rows[-1][0], actors), flush=True)
        src = VideoSource(str(avi), W, H)
        if not src.open():
            print(f"the recorded {avi.name} does not open", file=sys.stderr)
            return 1
        video_tally = Tally()
        for k, truth in enumerate(recorded):
            frame = src.read()
            if frame is None:
                break
            judge(video_tally, f"video frame {k}", detect_objects(frame, hue), truth)
            turned_down(video_tally, frame, hue)
        src.close()
        rows.append(("the five scenes' frames as an MJPG .avi, read by the camera service's VideoSource",
                     video_tally))
        print(row(rows[-1][0], video_tally), flush=True)
    took = time.monotonic() - started
    write(args.out, rows, args, took)
    print(f"wrote {args.out} ({took:.0f} s)")
    return 0


def write(path: Path, rows: list[tuple[str, Tally]], args: argparse.Namespace, took: float) -> None:
    p = PerceptionParams()
    lines = [
        "# Perception told no colours: false detections on robot_sim's scenes",
        "",
        f"Generated by `scripts/perception_results.py` (--seeds {args.seeds} --actors {args.actors}) at commit "
        f"{commit()}, {datetime.date.today().isoformat()}, on {machine()}; {took:.0f} s.",
        "",
        "Perception's default (no `objects` named): every compact blob of saturated colour is an object, named by "
        f"its hue class; saturation >= {p.min_saturation}, value >= {p.min_value}, area {p.min_area_px:g} px to "
        f"{p.max_area_frac:g} of the frame, cut by the frame's edge along at most {p.edge_cut:g} of its width, "
        f"elongation <= {p.max_elongation:g}, "
        f"solidity >= {p.min_solidity:g}, at least {p.surface_gap:g} of the frame's width from a same-hue "
        "surface (services/perception/deixis_perception/hues.py). Every frame of whole trials at 30 fps, 320x240, "
        "the eyes making a saccade to the ball half-way through; seed 0 without sensor noise, the others with "
        "sigma 2. A report is *false* when its centroid lies farther than the object's image radius (3 px at "
        "least) from every scene object in view (the balls, the cueing task's fixation mark); a *miss* is an "
        "object in view that no report matches (a ball behind the hand is one).",
        "",
        "The last column counts the saturated blobs (12 px or more) that the shape rule turned down, blob-frames "
        "by hue class and reason: what had to be told from objects (the red shirt and sleeves, the orange of a "
        "lit table or skin where they pass the saturation floor, a randomised actor's clothes).",
        "",
        "| frames of | frames | objects in view (object-frames) | reported | false (by name) | false per frame "
        "| missed | turned down (blob-frames) |",
        "|---|---|---|---|---|---|---|---|",
        *(row(name, t) for name, t in rows),
        "",
    ]
    falses = [f for name, t in rows if name != "all five scenes" for f in t.false_frames]
    if falses:
        lines += ["False detections, the first 20:", "", *(f"- {f}" for f in falses[:20]), ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
