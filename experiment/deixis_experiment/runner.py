"""The paper's experiment through the whole pipeline: each scenario in lock-step, its first saccade measured.

Per scenario, the fields service and robot_sim start fresh (so their trial counters and seeds line up: trial k
uses seed + k in both), the perception, features and gesture_nets services stay up throughout. robot_sim
runs `trials` trials of the scenario in lock-step and then exits; the fields service records the inputs it
integrated, which are replayed through the field engine alone to check that the bus adds nothing.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from deixis_proto import ACK, ACTIVATION, GAZE, SACCADE, TRUTH
from deixis_runtime import Bus
from deixis_runtime.testing import wait_for

from .launcher import Launcher, wait_live
from .observer import Observer, TrialRecord
from .paper import BALL_ANGLE_RAD, INCONGRUENT_POINT_RAD, PAPER_ONSET_STEP
from .stats import describe

log = logging.getLogger("deixis.experiment")
STAGES = ("perception", "features", "gesture_nets")


@dataclass
class ExperimentConfig:
    """What to run: scenarios, trials, seed, the geometry, and where results go."""

    scenarios: tuple[str, ...] = ("object", "congruent", "incongruent")
    trials: int = 1
    seed: int = 0
    ball_angle_rad: float = BALL_ANGLE_RAD
    point_angle_rad: float = INCONGRUENT_POINT_RAD
    duration_s: float = 2.0
    settle_s: float = 0.4
    out: Path | None = None
    model: str = "paper"
    viewer: str = "save"
    settings: dict[str, dict[str, Any]] = field(default_factory=dict)


def scenario_settings(cfg: ExperimentConfig, scenario: str) -> dict[str, Any]:
    s: dict[str, Any] = {"scenario": scenario, "clock": "lockstep", "trials": cfg.trials, "seed": cfg.seed,
                         "ball_angle_rad": cfg.ball_angle_rad, "duration_s": cfg.duration_s,
                         "end_after_saccade_s": cfg.settle_s}
    if scenario == "incongruent":
        s["pointed_angle_rad"] = cfg.point_angle_rad
    return {**s, **cfg.settings.get("robot_sim", {})}


def viewer_settings(cfg: ExperimentConfig) -> dict[str, Any] | None:
    """`off`: no viewer; `save`: a recording in out/deixis.rrd (open it with `rerun`); `serve`: the live web viewer."""
    if cfg.viewer == "off" or (cfg.viewer == "save" and cfg.out is None):
        return None
    s: dict[str, Any] = {"serve": cfg.viewer == "serve"}
    if cfg.out is not None:
        s["save_path"] = str(cfg.out / "deixis.rrd")
    return {**s, **cfg.settings.get("viewer", {})}


def fields_settings(cfg: ExperimentConfig, record_dir: Path | None) -> dict[str, Any]:
    s: dict[str, Any] = {"model": cfg.model, "seed": cfg.seed}
    if record_dir is not None:
        s["record_path"] = str(record_dir / "trial{trial}.json")
    return {**s, **cfg.settings.get("fields", {})}


class Run:
    """One experiment: the launcher, the experiment's own bus client, and the results."""

    def __init__(self, cfg: ExperimentConfig, launcher: Launcher, bus: Bus) -> None:
        self.cfg, self.launcher, self.bus = cfg, launcher, bus
        self.observer = Observer()
        for topic in (TRUTH, GAZE, ACTIVATION, SACCADE, ACK):
            bus.subscribe(topic, lambda m: self.observer.add(m))

    def start_stages(self) -> None:
        for name in STAGES:
            self.launcher.start(name, self.cfg.settings.get(name, {}))
        viewer = viewer_settings(self.cfg)
        if viewer is not None:
            self.launcher.start("viewer", viewer)

    def scenario(self, name: str) -> dict[str, Any]:
        cfg = self.cfg
        record_dir = cfg.out / "records" / name if cfg.out else None
        if record_dir:
            record_dir.mkdir(parents=True, exist_ok=True)
        self.observer = Observer()
        self.launcher.start("fields", fields_settings(cfg, record_dir))
        wait_live(self.bus, [*STAGES, "fields"], 90, self.launcher)
        t0 = time.monotonic()
        self.launcher.start("robot_sim", scenario_settings(cfg, name))
        budget = 60.0 + cfg.trials * cfg.duration_s * 30
        if not self.launcher.wait("robot_sim", budget):
            log.error("%s: robot_sim did not finish its %d trials within %.0f s", name, cfg.trials, budget)
        wall_s = time.monotonic() - t0
        self._drain_in_flight()
        self.launcher.stop("robot_sim")
        self.launcher.stop("fields")
        trials = [t for t in self.observer.snapshot() if t.frames]
        result = summarise(name, trials, wall_s)
        if record_dir:
            result["replay"] = replay_check(record_dir, trials)
        if cfg.out and trials:
            result["figure"] = str(figure(trials[0], cfg.out / f"figure2_{name}.png", name))
        return result


    def _drain_in_flight(self, timeout_s: float = 2.0) -> None:
        """robot_sim has exited, so the fields service acked every frame, after publishing that frame's saccade
        and activation; wait until this process has seen every ack, so nothing of the last frame is lost."""
        def all_acked() -> bool:
            return all(t.acks >= t.frames for t in self.observer.snapshot())

        try:
            wait_for(all_acked, timeout_s, what="the last frames' acks")
        except TimeoutError:
            log.warning("not every frame's ack arrived within %.1f s; the summary may miss the last frames", timeout_s)


def summarise(name: str, trials: list[TrialRecord], wall_s: float) -> dict[str, Any]:
    rows = [t.summary() for t in trials]
    onsets = [r["onset_step"] for r in rows if r["onset_step"] is not None]
    errors = [r["landing_error_deg"] for r in rows if r["landing_error_deg"] is not None]
    winners = [r["winner"] for r in rows if r["winner"]]
    out: dict[str, Any] = {
        "scenario": name,
        "paper_onset_step": PAPER_ONSET_STEP.get(name),
        "trials": len(rows),
        "saccades": len(onsets),
        "onset": describe(onsets),
        "landing_error_deg": describe(errors),
        "ball_share": winners.count("ball") / len(winners) if winners else None,
        "wall_s": wall_s,
        "frames": sum(t.frames for t in trials),
        "per_trial": rows,
    }
    return out


def replay_check(record_dir: Path, trials: list[TrialRecord]) -> dict[str, Any]:
    """Replay each recorded trial through the engine alone; the onset must equal the bus run's."""
    from deixis_fields.record import replay

    same, checked, mismatches = 0, 0, []
    for t in trials:
        path = record_dir / f"trial{t.index}.json"
        if not path.exists():
            continue
        events, _, _ = replay(path)
        alone = events[0].onset if events else None
        bus = t.first_saccade().onset_step if t.first_saccade() else None
        checked += 1
        if alone == bus:
            same += 1
        else:
            mismatches.append({"trial": t.index, "bus": bus, "engine_alone": alone})
    return {"checked": checked, "same_onset": same, "mismatches": mismatches}


def figure(trial: TrialRecord, path: Path, name: str) -> Path:
    from deixis_fields.figure import TrialHistory, plot_history

    h = trial.history()
    sac = trial.first_saccade()
    hist = TrialHistory(steps=h["steps"], fields=h["fields"], nodes=h["nodes"], coords=h["coords"],
                        onset=sac.onset_step if sac else -1, offset=-1,
                        landing=sac.angle_rad if sac else math.nan)
    return plot_history(hist, path, title=f"{name}: fields as the service computed them")


def table(results: list[dict[str, Any]]) -> str:
    cols = ("scenario", "paper", "onset (median)", "95% CI", "n", "landing err", "ball won")
    widths = (12, 6, 15, 15, 7, 12, 9)
    lines = [_row(cols, widths)]
    lines.append("-" * len(lines[0]))
    for r in results:
        o, err, share = r["onset"], r["landing_error_deg"].get("median"), r["ball_share"]
        cells = (
            r["scenario"],
            str(r["paper_onset_step"] or "-"),
            f"{o['median']:.0f}" if o.get("median") is not None else "none",
            f"[{o['ci95'][0]:.0f}, {o['ci95'][1]:.0f}]" if o.get("ci95") else "-",
            f"{r['saccades']}/{r['trials']}",
            f"{err:.1f} deg" if err is not None else "-",
            f"{100 * share:.0f} %" if share is not None else "-",
        )
        lines.append(_row(cells, widths))
    return "\n".join(lines)


def _row(cells: tuple[str, ...], widths: tuple[int, ...]) -> str:
    return " ".join(f"{c:<{w}}" if i == 0 else f"{c:>{w}}" for i, (c, w) in enumerate(zip(cells, widths, strict=True)))


def order_ok(results: list[dict[str, Any]]) -> bool | None:
    med = {r["scenario"]: r["onset"].get("median") for r in results}
    if not all(med.get(k) is not None for k in ("object", "congruent", "incongruent")):
        return None
    return bool(med["congruent"] < med["object"] < med["incongruent"])


def to_jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: to_jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
