"""The paper's experiment through the whole pipeline: each scenario in lock-step, every saccade measured.

The first saccade's onset is what the paper reports and what the table prints; every later saccade, where each
landed and the on-ball share after the first fixation are scored too (scoring.py), since a robot that reaches
the ball and then leaves it has not done its job.

Per scenario, the fields service and robot_sim start fresh (so their trial counters and seeds line up: trial k
uses seed + k in both), the perception, features and gesture_nets services stay up throughout. robot_sim
runs `trials` trials of the scenario in lock-step and then exits; the fields service records the inputs it
integrated (to a temporary folder without --out), which are replayed through the field engine alone to check
that the bus adds nothing, and to pair each trial with the field model's (paired.py).

One window for every onset: a trial lasts the scenario's protocol t_max (paper.protocol.toml: 3000 steps,
3 s of sim time) unless --duration-s says otherwise, and the pipeline, its replays and the field model's
trials are all censored there (window_steps). The pipeline once ran 2 s against the protocols' 3 s, so a slow
trial counted as a saccade in the model and as none in the pipeline.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from deixis_proto import ACK, ACTIVATION, GAZE, SACCADE, TRUTH, Topic, info_key
from deixis_runtime import Bus
from deixis_runtime.polling import wait_for

from .launcher import Launcher, ServiceFailed, wait_live
from .model_alone import aim_errors, compare, figure_2d, is_2d
from .observer import Observer, TrialRecord
from .paired import paired_statistics
from .paper import BALL_ANGLE_RAD, INCONGRUENT_POINT_RAD, PAPER_ONSET_STEP, TWO_OBJECTS
from .report import order_ok, table, to_jsonable  # noqa: F401  (the runner's names before report.py)
from .scoring import RULES, two_object_figures
from .stats import describe, onset_stats

log = logging.getLogger("deixis.experiment")
STAGES = ("perception", "features", "gesture_nets")
# In lock-step a frame waits this long for a stage's answer (the live default, 0.5 s, would let a stage slowed
# by a loaded machine change the result: the frame would go on with the held value). A frame a stage missed
# comes again before then: robot_sim resends a frame unacknowledged for lockstep_timeout_s (2 s).
LOCKSTEP_INPUT_TIMEOUT_S = 5.0
# whose decision a landing error measures: the paper model's 1-D angle has no distance, so robot_sim snaps it to
# a seen object (motor.py); a 2-D model's command is a place, aimed at as it is
LANDING_IS = {
    "1-D": "robot_sim's snap: the eyes go to the seen object nearest the commanded image angle (within 0.35 rad), "
           "so the error is the motor's, not the model's",
    "2-D": "the model's own: robot_sim aims at the command's 2-D target (target_deg) with no snap",
}


@dataclass
class ExperimentConfig:
    """What to run: scenarios, trials, seed, the geometry, and where results go."""

    scenarios: tuple[str, ...] = ("object", "congruent", "incongruent")
    trials: int = 1
    seed: int = 0
    ball_angle_rad: float = BALL_ANGLE_RAD
    point_angle_rad: float = INCONGRUENT_POINT_RAD
    duration_s: float | None = None  # None: the protocol's t_max for the scenario (window_steps)
    settle_s: float = 0.4
    out: Path | None = None
    model: str = "paper"
    viewer: str = "save"
    vary_scene: float = 0.0  # robot_sim's vary_scene: 0 every trial the same scene, 1 varied (variation.py)
    settings: dict[str, dict[str, Any]] = field(default_factory=dict)


def fields_model(cfg: ExperimentConfig, fields: dict[str, Any] | None = None) -> str:
    """The fields model a scenario runs: a scenario's own fields settings, else --set fields.model, else cfg's."""
    return str((fields or {}).get("model", cfg.settings.get("fields", {}).get("model", cfg.model)))


def window_steps(cfg: ExperimentConfig, scenario: str) -> int:
    """The one censoring window of a scenario, in model steps (1 step = 1 ms of sim time): --duration-s where
    given, else the fields model's protocol t_max for the scenario, else (two_objects, which has no protocol)
    its scene file's length. robot_sim's trial lasts this long and the field model's trials are cut there."""
    from deixis_fields.builder import STEP_MS
    from deixis_fields.spec import ProtocolSpec, SpecError

    if cfg.duration_s is not None:
        return round(cfg.duration_s * 1000 / STEP_MS)
    model = fields_model(cfg)
    try:
        return ProtocolSpec.load(model).condition(scenario).t_max
    except (KeyError, SpecError, OSError):
        from deixis_robot_sim.scenario import load_scenario

        return round(load_scenario(scenario).duration_s * 1000 / STEP_MS)


def scenario_settings(cfg: ExperimentConfig, scenario: str) -> dict[str, Any]:
    s: dict[str, Any] = {"scenario": scenario, "clock": "lockstep", "trials": cfg.trials, "seed": cfg.seed,
                         "ball_angle_rad": cfg.ball_angle_rad, "duration_s": window_steps(cfg, scenario) / 1000,
                         "end_after_saccade_s": cfg.settle_s}
    if cfg.vary_scene > 0:
        s["vary_scene"] = cfg.vary_scene
    if scenario == TWO_OBJECTS:  # the scene as its file sets it, run to its end: its point is the second saccade
        s = {k: v for k, v in s.items() if k not in ("ball_angle_rad", "duration_s", "end_after_saccade_s")}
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
    s: dict[str, Any] = {"model": cfg.model, "seed": cfg.seed, "input_timeout_s": LOCKSTEP_INPUT_TIMEOUT_S}
    if record_dir is not None:
        s["record_path"] = str(record_dir / "trial{trial}.json")
    return {**s, **cfg.settings.get("fields", {})}


class Run:
    """One experiment: the launcher, the experiment's own bus client, and the results."""

    def __init__(self, cfg: ExperimentConfig, launcher: Launcher, bus: Bus) -> None:
        self.cfg, self.launcher, self.bus = cfg, launcher, bus
        self.observer = Observer()
        # what a user watching the command sees, one line at a time (the CLI writes them to stderr): a scenario's
        # trials take minutes, and silence for minutes reads as a hang
        self.progress: Callable[[str], None] = lambda _line: None
        self.noise_method: str | None = None  # the fields service's, from its info (the summary names it)
        topics: tuple[Topic[Any], ...] = (TRUTH, GAZE, ACTIVATION, SACCADE, ACK)
        for topic in topics:
            bus.subscribe(topic, lambda m: self.observer.add(m))

    def start_stages(self) -> None:
        for name in STAGES:  # perception as a user gets it: told no colours, it sees each scene's balls
            self.launcher.start(name, self.cfg.settings.get(name, {}))
        viewer = viewer_settings(self.cfg)
        if viewer is not None:
            self.launcher.start("viewer", viewer)

    def scenario(self, name: str, robot_sim: dict[str, Any] | None = None,
                 fields: dict[str, Any] | None = None) -> dict[str, Any]:
        """Run one scenario's trials and summarise them. `robot_sim`: that service's settings in place of the
        paper scenario's (the cueing task's conditions, cueing.py); `fields`: settings over the fields'."""
        cfg = self.cfg
        if cfg.out:
            record_dir = cfg.out / "records" / name
        else:  # recorded all the same: the replay check and the pairing need each trial's inputs
            self._records = getattr(self, "_records", None) or tempfile.TemporaryDirectory(prefix="deixis-records-")
            record_dir = Path(self._records.name) / name
        record_dir.mkdir(parents=True, exist_ok=True)
        given = (robot_sim or {}).get("duration_s")
        window = round(float(given) * 1000) if given is not None else window_steps(cfg, name)
        self.observer = Observer()
        self.launcher.start("fields", {**fields_settings(cfg, record_dir), **(fields or {})})
        self.progress(f"{name}: waiting for {', '.join([*STAGES, 'fields'])} to be live")
        wait_live(self.bus, [*STAGES, "fields"], 90, self.launcher)
        self.noise_method = self._fields_noise_method()
        t0 = time.monotonic()
        self.launcher.start("robot_sim", robot_sim if robot_sim is not None else scenario_settings(cfg, name))
        self.progress(f"{name}: running {cfg.trials} trial(s) in lock-step")
        budget = 60.0 + cfg.trials * window / 1000 * 30
        reported: set[int] = set()
        while not self.launcher.wait("robot_sim", 0.5):
            self._report_trials(name, reported, ended=False)
            if time.monotonic() - t0 > budget:
                log.error("%s: robot_sim did not finish its %d trials within %.0f s", name, cfg.trials, budget)
                break
        wall_s = time.monotonic() - t0
        dead = self.launcher.failed().get("robot_sim")
        if dead is not None:  # it ended on an error, not after its trials: a table of none would read as a result
            self.launcher.stop("fields")
            raise ServiceFailed(f"robot_sim exited during {name}: {dead}")
        self._drain_in_flight()
        self.launcher.stop("robot_sim")
        self.launcher.stop("fields")
        self._report_trials(name, reported, ended=True)
        trials = [t for t in self.observer.snapshot() if t.frames]
        crossings = threshold_steps(record_dir, trials)
        result = summarise(name, trials, wall_s, crossings, window)
        result["noise_method"] = self.noise_method
        result["replay"] = replay_check(record_dir, trials)
        model = fields_model(cfg, fields)
        flat = not is_2d(model)
        result["model"] = model
        result["landing_is"] = LANDING_IS["1-D" if flat else "2-D"]
        if not flat:
            for t, row in zip(trials, result["per_trial"], strict=True):
                row.update(aim_errors(t))
            result["aim_error_deg"] = describe([r["aim_error_deg"] for r in result["per_trial"]])
            result["landed_minus_aimed_deg"] = describe([r["landed_minus_aimed_deg"] for r in result["per_trial"]])
            result["replay"]["why_none"] = "a 2-D model records no inputs (retina_driver.py): nothing to replay"
        if robot_sim is None and name in PAPER_ONSET_STEP and flat:  # a scene the field model has a protocol of
            self.progress(f"{name}: pairing {len(trials)} trial(s) with the field model's, replaying their inputs")
            result["paired"] = paired_statistics(name, trials, result["per_trial"], record_dir, window,
                                                 self.noise_method)
        elif robot_sim is None and name in PAPER_ONSET_STEP:
            self.progress(f"{name}: the field model alone on the same {len(trials)} trial(s), the scene's places")
            result["model_alone"] = compare(model, name, trials, result["per_trial"], cfg.seed, window,
                                            {**cfg.settings.get("fields", {}), **(fields or {})})
        if cfg.out and trials:
            shown = median_trial(trials, window)
            result["figure"] = str(figure(shown, cfg.out / f"figure2_{name}.png", name, trials, window,
                                          two_d=not flat))
            if not flat and name in PAPER_ONSET_STEP:
                made = figure_2d(model, name, shown, cfg.out / f"figure2d_{name}.png", cfg.seed,
                                 {**cfg.settings.get("fields", {}), **(fields or {})})
                result["figure_2d"] = str(made) if made is not None else None
            result["figure_trial"] = shown.index
        return result

    def _report_trials(self, name: str, reported: set[int], ended: bool) -> None:
        """One progress line per finished trial (a later trial's frames have begun, or robot_sim has ended)."""
        trials = [t for t in self.observer.snapshot() if t.frames]
        newest = max((t.index for t in trials), default=-1)
        for t in trials:
            if t.index in reported or (t.index == newest and not ended):
                continue
            reported.add(t.index)
            first = t.first_saccade()
            what = f"first saccade at step {first.onset_step}" if first is not None else "no saccade"
            self.progress(f"{name}: trial {t.index + 1}/{self.cfg.trials}: {what} ({t.frames} frames)")

    def _fields_noise_method(self) -> str | None:
        """The noise method the fields service integrates with (its info; None if it does not answer): the
        same seed gives other trials under another method."""
        for info in self.bus.query(info_key("fields", self.bus.prefix), timeout_s=2.0):
            if info.get("noise_method"):
                return str(info["noise_method"])
        return None

    def _drain_in_flight(self, timeout_s: float = 2.0) -> None:
        """robot_sim has exited, so the fields service acked every frame, after publishing that frame's saccade
        and activation; wait until this process has seen every ack, so nothing of the last frame is lost."""
        def all_acked() -> bool:
            return all(t.acks >= t.frames for t in self.observer.snapshot())

        try:
            wait_for(all_acked, timeout_s, what="the last frames' acks")
        except TimeoutError:
            log.warning("not every frame's ack arrived within %.1f s; the summary may miss the last frames", timeout_s)


def summarise(name: str, trials: list[TrialRecord], wall_s: float,
              crossings: dict[int, int | None] | None = None, window: int | None = None) -> dict[str, Any]:
    """Per scenario: the first saccade's onset (the reset node's, as the table prints; no-saccade trials
    censored at `window`, default the paper protocol's for the scenario), the step s first crosses
    threshold, every saccade with its landing, the on-ball share after the first fixation, and the winners."""
    if window is None:
        window = window_steps(ExperimentConfig(), name)
    rows = [t.summary() for t in trials]
    for t, r in zip(trials, rows, strict=True):
        if crossings is not None and t.index in crossings:
            r["s_threshold_step"], r["s_threshold_from"] = crossings[t.index], "replay, step by step"
        else:
            r["s_threshold_step"], r["s_threshold_from"] = t.s_threshold_step(), "activation snapshots"
    first = [r["onset_step"] for r in rows]
    errors = [r["landing_error_deg"] for r in rows if r["landing_error_deg"] is not None]
    every = [s for r in rows for s in r["saccade_list"]]
    winners = [r["winner"] for r in rows if r["winner"]]
    out: dict[str, Any] = {
        "scenario": name,
        "paper_onset_step": PAPER_ONSET_STEP.get(name),
        "onset_is": "the reset node's onset of the first saccade (SaccadeCommand.onset_step), as in the table",
        "trials": len(rows),
        "saccades": sum(v is not None for v in first),
        "window_steps": window,
        "saccades_total": len(every),
        "saccades_per_trial": describe([r["saccades"] for r in rows]),
        "onset": onset_stats(first, window),
        "s_threshold_step": describe([r["s_threshold_step"] for r in rows]),
        "landing_error_deg": describe(errors),
        "landing_error_every_saccade_deg": describe([s["landing_error_deg"] for s in every]),
        "on_ball_share": describe([r["on_ball_share"] for r in rows]),
        "final_error_deg": describe([r["final_error_deg"] for r in rows]),
        "winners": {w: winners.count(w) for w in ("ball", "pointed place", "elsewhere")},
        "ball_share": winners.count("ball") / len(winners) if winners else None,
        "rules": RULES,
        "wall_s": wall_s,
        "frames": sum(t.frames for t in trials),
        "per_trial": rows,
    }
    if name == TWO_OBJECTS:
        out.update(two_object_figures(trials))
    return out


def replay_check(record_dir: Path, trials: list[TrialRecord]) -> dict[str, Any]:
    """Replay each recorded trial through the engine alone; the onset must equal the bus run's."""
    from deixis_fields.service.record import replay

    same, checked, mismatches = 0, 0, []
    for t in trials:
        path = record_dir / f"trial{t.index}.json"
        if not path.exists():
            continue
        events, _, _ = replay(path)
        alone = events[0].onset if events else None
        first = t.first_saccade()
        bus = first.onset_step if first else None
        checked += 1
        if alone == bus:
            same += 1
        else:
            mismatches.append({"trial": t.index, "bus": bus, "engine_alone": alone})
    return {"checked": checked, "same_onset": same, "mismatches": mismatches}


def threshold_steps(record_dir: Path, trials: list[TrialRecord]) -> dict[int, int | None]:
    """Per trial with a record: the first step s crosses threshold, integrated again step by step."""
    from .threshold import first_crossing

    out = {}
    for t in trials:
        path = record_dir / f"trial{t.index}.json"
        if path.exists():
            out[t.index] = first_crossing(path)
    return out


def median_trial(trials: list[TrialRecord], window: int | None = None) -> TrialRecord:
    """The trial whose first onset is nearest the median onset (the lower index on a tie), so Figure 2 shows a
    typical trial, not the first one. With `window`, the median is the table's: a trial without a saccade
    counts as censored at the window, in the median and as a candidate (where most trials make none, the one
    shown makes none); without it, trials without a saccade are left out (trial 0 when none has one)."""
    onsets = {t.index: c.onset_step for t in trials if (c := t.first_saccade()) is not None}
    if window is not None:
        onsets = {t.index: onsets.get(t.index, window) for t in trials}
    if not onsets:
        return trials[0]
    med = float(np.median(list(onsets.values())))
    best = min(onsets, key=lambda k: (abs(onsets[k] - med), k))
    return next(t for t in trials if t.index == best)


def figure_title(name: str, trial: TrialRecord, trials: list[TrialRecord], window: int | None = None) -> str:
    """Figure 2's title: which trial, by which rule, and where its first saccade went, saying so plainly when
    that was not the ball (the median trial of a scenario whose saccades mostly win the ball may not)."""
    onsets = [c.onset_step if (c := t.first_saccade()) is not None else window for t in trials]
    known = [o for o in onsets if o is not None]
    med = f"{float(np.median(known)):g} steps" if known else "none"
    censored = f", no saccade counted at {window}" if window is not None else ""
    rule = f"the trial whose first onset is nearest the median ({med} over {len(trials)} trials{censored})"
    row = trial.summary()
    won = [r["winner"] for t in trials if (r := t.summary())["winner"]]
    if row["onset_step"] is None:
        went = "no saccade within the trial; fields as the service computed them"
    elif row["winner"] == "ball":
        went = (f"first saccade's onset at step {row['onset_step']}, to the ball ({won.count('ball')} of "
                f"{len(won)} trials' first saccades went there)")
    else:
        went = (f"first saccade's onset at step {row['onset_step']} did NOT go to the ball: it went to the "
                f"{row['winner']} (as {won.count(row['winner'])} of {len(won)} trials' first saccades did; "
                f"{won.count('ball')} went to the ball)")
    return f"{name}, trial {trial.index}: {rule}\n{went}"


def figure(trial: TrialRecord, path: Path, name: str, trials: list[TrialRecord] | None = None,
           window: int | None = None, two_d: bool = False) -> Path:
    """Figure 2 of one pipeline trial from the activations the fields service published. `two_d`: a 2-D model
    publishes each field's maximum over elevation per azimuth sample (retina_driver.activation), so the x axis
    is the azimuth in degrees and says so; `deixis fields simulate --model retina --plot` draws the 2-D fields."""
    from deixis_fields.figure import TrialHistory, plot_history

    h = trial.history()
    sac = trial.first_saccade()
    hist = TrialHistory(steps=h["steps"], fields=h["fields"], nodes=h["nodes"], coords=h["coords"],
                        onset=sac.onset_step if sac else -1, offset=-1,
                        landing=sac.angle_rad if sac else math.nan)
    if two_d:
        hist.coords = np.degrees(hist.coords)
        hist.space_label = "azimuth (deg from the line of sight); each field's maximum over elevation"
    return plot_history(hist, path, title=figure_title(name, trial, trials or [trial], window))
