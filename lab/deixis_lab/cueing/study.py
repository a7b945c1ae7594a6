"""The infant pointing-cueing task (Rohlfing, Longo & Bertenthal 2012), past the paper: protocols, runs, table.

The paper closes by proposing to compare the model with infants cued by a pointing hand. The protocols are data
(models/cueing.protocol.toml): the hand fixated at the centre, a cue (dynamic pointing, static pointing, motion
without pointing, the hand moving against its finger, or none), then after an SOA of 100 or 500 ms a target at
the cued side (congruent) or the other (incongruent). Every protocol there cues the left; here each runs also
mirrored (cue right), half of a cell's trials each way, so the model's left/right noise draws cancel out as the
infants' side counterbalancing does. The congruent and incongruent cells of one cue use the same noise trial for
trial (common random numbers): their inputs are equal until the target comes, so a trial's two latencies differ
only by where the target is, and the cueing effect is the median of these paired differences, with the
distribution-free CI of `summary.median_ci`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields.executor import Executor, merge_trials, run_header, run_trials, trial_tasks
from deixis_fields.figure import save_figure
from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
from deixis_fields.summary import median_ci, proportion_ci
from deixis_fields.trial import BatchResult, TrialSetup, run_condition

KINDS = ("none", "dynamic", "static", "motion", "against")
SOAS = (100, 500)
HANDS = ("goes", "stays")
POSITIONED = ("object", "edge", "flow")  # the inputs with a place; the level inputs (drives) have none
MIRRORED = "~right"


def protocol_name(kind: str, soa: int, congruent: bool = True, hand: str = "goes") -> str:
    """The protocol file's name of a cell: `cue_dynamic_soa100_congruent`, `cue_none_soa500_stays`, ..."""
    if kind not in KINDS or soa not in SOAS or hand not in HANDS:
        raise SpecError(f"no cueing protocol for kind {kind!r} (of {KINDS}), SOA {soa} (of {SOAS}), hand {hand!r}")
    name = f"cue_{kind}_soa{soa}"
    if kind != "none":
        name += "_congruent" if congruent else "_incongruent"
    return name + ("_stays" if hand == "stays" else "")


def with_mirrors(protocols: ProtocolSpec, lo: float, hi: float) -> ProtocolSpec:
    """The protocol file plus, for every `cue_*` protocol, its mirror image about the fovea (x -> lo + hi - x)."""
    data = copy.deepcopy(protocols.data)
    for name in protocols.names:
        if not name.startswith("cue_"):
            continue
        cond, table = protocols.condition(name), data["protocols"][name]
        stimuli = [{**s, "position": lo + hi - p.position} if s["input"] in POSITIONED else dict(s)
                   for s, p in zip(table["stimuli"], cond.stimuli, strict=True)]
        if cond.scoring.target is None:
            raise SpecError(f"protocol {name!r}: a cue protocol needs a scoring target to mirror")
        scoring = {**table.get("scoring", {}), "target": lo + hi - cond.scoring.target}
        data["protocols"][name + MIRRORED] = {**table, "stimuli": stimuli, "scoring": scoring,
                                              "doc": f"the mirror image of {name}"}
    return ProtocolSpec(data, source=protocols.source, params=dict(protocols.params))


@dataclass(frozen=True)
class CueCell:
    """One cell: where the first saccades went and how soon after the target, over both cued sides."""

    kind: str
    soa: int
    congruent: bool | None  # None: no cue, no congruence
    trials: int
    anticipations: int  # first saccade before the target came
    saccades: int  # first saccades after the target came
    to_target: int
    share_to_target: float  # of the saccades after the target
    share_ci95: tuple[float, float]
    latency_median: float  # onset - target onset, first saccades that went to the target
    latency_ci95: tuple[float, float]
    latency_mean: float


@dataclass(frozen=True)
class CueEffect:
    """Incongruent - congruent latency of one cue and SOA: paired over the trials where both went to the target."""

    kind: str
    soa: int
    pairs: int
    median: float
    ci95: tuple[float, float]
    difference_of_medians: float


def _halves(grid: ProtocolSpec, name: str, trials: int, seed: int) -> list[tuple[str, int, int]]:
    """A cell's two halves as (condition, trials, seed): cued left with seed 2·seed, mirrored with 2·seed + 1."""
    out = []
    for side, (suffix, n) in enumerate((("", (trials + 1) // 2), (MIRRORED, trials // 2))):
        if n:
            out.append((name + suffix, n, 2 * seed + side))
    return out


def _scored(grid: ProtocolSpec, results: list[tuple[str, BatchResult]]
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per trial of a cell's halves (cued left, then cued right): latency to the target (NaN: none), saccade
    after / before it."""
    lat, after, before = [], [], []
    for cond_name, res in results:
        cond = grid.condition(cond_name)
        t_target, tol = cond.scoring.rt_origin_step, cond.scoring.tolerance
        late = res.onset >= t_target
        hit = late & (np.abs(res.landing - cond.scoring.target) <= tol)
        lat.append(np.where(hit, res.onset - t_target, np.nan))
        after.append(late)
        before.append((res.onset >= 0) & ~late)
    return np.concatenate(lat), np.concatenate(after), np.concatenate(before)


def _cell(kind: str, soa: int, congruent: bool | None, lat: np.ndarray, after: np.ndarray,
          before: np.ndarray) -> CueCell:
    hits = lat[np.isfinite(lat)]
    k, n = int(hits.size), int(after.sum())
    return CueCell(kind, soa, congruent, int(lat.size), int(before.sum()), n, k, k / n if n else math.nan,
                   proportion_ci(k, n), float(np.median(hits)) if k else math.nan, median_ci(hits),
                   float(hits.mean()) if k else math.nan)


def run_cueing(model: ModelSpec, protocols: ProtocolSpec, trials: int, seed: int, hand: str = "goes",
               kinds: tuple[str, ...] = KINDS, soas: tuple[int, ...] = SOAS, batch: int = 500,
               device: str = "numpy", progress: Callable[[int], Any] | None = None,
               executor: Executor | None = None, chunk: int | None = None, stream: Path | None = None
               ) -> tuple[list[CueCell], list[CueEffect]]:
    """Every (cue kind, SOA, congruence) cell, `trials` trials each; the cueing effect of every cue and SOA.

    The cued-left half of a cell uses noise `default_rng([2·seed, k])`, the cued-right half `[2·seed + 1, k]`,
    the same in every cell (common random numbers). With an `executor` (executor.py: here, a local Ray or a
    cluster) every half-cell runs as chunks of `chunk` trials (default `batch`), all cells at once; `stream`
    keeps each finished chunk (a rerun resumes). The trials, and so the table, are the same either way.
    """
    space = model.resolve()["space"]
    grid = with_mirrors(protocols, space["min"], space["max"])
    plan = [(kind, soa, congruent, protocol_name(kind, soa, congruent, hand))
            for kind in kinds for soa in soas for congruent in ((True,) if kind == "none" else (True, False))]
    halves = {name: _halves(grid, name, trials, seed) for *_, name in plan}
    setups = {s: TrialSetup(model, grid, s, batch=batch, device=device) for h in halves.values() for _, _, s in h}
    ran = (_on_executor(grid, halves, setups, executor, chunk or batch, stream, progress, trials=trials)
           if executor is not None else
           {c: run_condition(setups[s], c, n, progress) for h in halves.values() for c, n, s in h})
    cells, effects = [], []
    runs: dict[bool, np.ndarray] = {}
    for kind, soa, congruent, name in plan:
        lat, after, before = _scored(grid, [(c, ran[c]) for c, _, _ in halves[name]])
        runs[congruent] = lat
        cells.append(_cell(kind, soa, None if kind == "none" else congruent, lat, after, before))
        if kind != "none" and not congruent:
            effects.append(_effect(kind, soa, runs[True], runs[False]))
    return cells, effects


def _on_executor(grid: ProtocolSpec, halves: dict[str, list[tuple[str, int, int]]], setups: dict[int, TrialSetup],
                 executor: Executor, chunk: int, stream: Path | None, progress: Callable[[int], Any] | None,
                 **what: Any) -> dict[str, BatchResult]:
    """Every half-cell's trials as chunks on `executor`, in one map; each half-cell's merged BatchResult."""
    jobs = [(c, n, s) for h in halves.values() for c, n, s in h]
    tasks = [trial_tasks(setups[s], c, n, chunk, key=f"{c}|{s}") for c, n, s in jobs]
    first = next(iter(setups.values()))
    header = run_header(first, what="cueing", chunk=chunk, **what)
    header["seed"] = sorted(setups)  # the halves' seeds, 2·seed and 2·seed + 1
    flat = executor.map(run_trials, [t for ts in tasks for t in ts], stream, header, progress)
    out, at = {}, 0
    for (c, _, s), ts in zip(jobs, tasks, strict=True):
        out[c] = merge_trials(setups[s], c, flat[at:at + len(ts)])
        at += len(ts)
    return out


def _effect(kind: str, soa: int, congruent: np.ndarray, incongruent: np.ndarray) -> CueEffect:
    both = np.isfinite(congruent) & np.isfinite(incongruent)
    diff = incongruent[both] - congruent[both]
    c, i = congruent[np.isfinite(congruent)], incongruent[np.isfinite(incongruent)]
    dom = float(np.median(i) - np.median(c)) if c.size and i.size else math.nan
    return CueEffect(kind, soa, int(both.sum()), float(np.median(diff)) if diff.size else math.nan,
                     median_ci(diff), dom)


def pattern(effects: list[CueEffect]) -> dict[str, dict[str, Any]]:
    """Rohlfing et al.'s qualitative pattern per SOA, as checks on the model's effects.

    dynamic: CI above zero; static: CI includes zero or the effect under a third of the dynamic one; against:
    likewise (no cueing by the finger when the hand moves the other way).
    """
    by = {(e.kind, e.soa): e for e in effects}
    out: dict[str, dict[str, Any]] = {}
    for soa in sorted({e.soa for e in effects}):
        dyn = by.get(("dynamic", soa))
        checks: dict[str, Any] = {}
        if dyn is not None:
            checks["dynamic_cues"] = bool(dyn.ci95[0] > 0)
            for kind in ("static", "against"):
                e = by.get((kind, soa))
                if e is not None:
                    checks[f"{kind}_does_not"] = bool(e.ci95[0] <= 0 <= e.ci95[1]
                                                      or abs(e.median) < abs(dyn.median) / 3)
        checks["all"] = all(checks.values())
        out[str(soa)] = checks
    return out


# Bertenthal, Boyer & Harding (2014), "When do infants begin to follow a point?", Developmental Psychology 50(8):
# 2036-2048, doi:10.1037/a0037152. What its abstract (ERIC EJ1051731; the publisher's page) reports: 4- and
# 6-month-olds in a spatial cueing paradigm, Experiment 1 at an SOA of 500 ms, Experiment 2 at 100 ms; the
# younger infants shifted attention the cued way for a pointing gesture and for a foil (same size and shape) at
# both SOAs, the older ones only for the pointing gesture and only at 100 ms. The latencies and effect sizes
# were not found, so the comparison is of this pattern only: (infants' age, SOA) -> the pointing gesture cues.
# The model's ages stand in for the infants' as Rohlfing et al.'s 4.5 and 6.5 months do (5 and 7: the nearest
# IOWA vectors); the gesture is taken to be the model's `dynamic` cue (the hand's appearance and reach along the
# pointing line), its `static` cue shown beside it (were the gesture a still hand, it is the row to read).
BERTENTHAL_2014 = {("4", 100): True, ("4", 500): True, ("6", 100): True, ("6", 500): False}
BERTENTHAL_AGES = {"4": "5", "6": "7"}  # infants' months -> the model's variant


def bertenthal(effects: dict[str, list[CueEffect]], kinds: tuple[str, ...] = ("dynamic", "static")
               ) -> list[dict[str, Any]]:
    """The model's prediction for Bertenthal et al.'s age x SOA pattern beside it: one row per (infants' age, SOA,
    cue kind) from the model's effects by its age (`effects["5"]`, `effects["7"]`). The model cues where its
    paired effect's 95 % CI lies above 0; it agrees where that is what the infants did."""
    rows = []
    for (infant, soa), published in BERTENTHAL_2014.items():
        age = BERTENTHAL_AGES[infant]
        by = {(e.kind, e.soa): e for e in effects.get(age, [])}
        for kind in kinds:
            e = by.get((kind, soa))
            if e is None:
                continue
            cues = bool(math.isfinite(e.ci95[0]) and e.ci95[0] > 0)
            rows.append({"infants_months": infant, "model_months": age, "soa": soa, "kind": kind,
                         "published_cues": published, "effect": _clean(e.median), "ci95": _clean(e.ci95),
                         "pairs": e.pairs, "model_cues": cues, "agrees": cues == published})
    return rows


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, tuple | list):
        return [_clean(x) for x in v]
    return v


def to_json(cells: list[CueCell], effects: list[CueEffect]) -> dict[str, Any]:
    """Cells, effects and the pattern checks as plain JSON values (NaN -> null)."""
    def plain(x: Any) -> dict[str, Any]:
        return {k: _clean(v) for k, v in asdict(x).items()}

    return {"cells": [plain(c) for c in cells], "effects": [plain(e) for e in effects], "pattern": pattern(effects)}


def _ci(m: float, ci: tuple[float, float], scale: float = 1.0) -> str:
    if not math.isfinite(m):
        return "-"
    return f"{m * scale:.0f} [{ci[0] * scale:.0f}, {ci[1] * scale:.0f}]"


def format_table(cells: list[CueCell], effects: list[CueEffect]) -> str:
    """One row per cue kind and SOA: congruent and incongruent latency and share, and the cueing effect."""
    by = {(c.kind, c.soa, c.congruent): c for c in cells}
    eff = {(e.kind, e.soa): e for e in effects}
    head = (f"{'cue':<8} {'SOA':>4}  {'congruent latency':>18} {'share %':>13}  {'incongruent latency':>19} "
            f"{'share %':>13}  {'effect (inc - con)':>18} {'pairs':>5}  antic.")
    rows = [head]
    for kind, soa in dict.fromkeys((c.kind, c.soa) for c in cells):
        con = by.get((kind, soa, True)) or by[kind, soa, None]
        inc = by.get((kind, soa, False))
        e = eff.get((kind, soa))

        def show(c: CueCell | None) -> tuple[str, str]:
            if c is None:
                return "", ""
            return _ci(c.latency_median, c.latency_ci95), _ci(c.share_to_target, c.share_ci95, 100)

        (cl, cs), (il, is_) = show(con), show(inc)
        antic = con.anticipations + (inc.anticipations if inc else 0)
        rows.append(f"{kind:<8} {soa:>4}  {cl:>18} {cs:>13}  {il:>19} {is_:>13}  "
                    f"{_ci(e.median, e.ci95) if e else '':>18} {e.pairs if e else '':>5}  {antic}")
    checks = pattern(effects)
    rows.append("Rohlfing et al.'s pattern (dynamic cues, static and against do not): "
                + "; ".join(f"SOA {s}: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in c.items())
                            for s, c in checks.items()))
    return "\n".join(rows)


def _bars(m: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Error-bar lengths below and above (never negative: a CI's end may round onto the median)."""
    return np.clip(np.array([m - lo, hi - m]), 0, None)


def plot_cueing(cells: list[CueCell], effects: list[CueEffect], path: str, title: str = "") -> str:
    """Three panels per cue kind and SOA: latency (congruent / incongruent), share to the target, the effect."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(dict.fromkeys((c.kind, c.soa) for c in cells))
    by = {(c.kind, c.soa, c.congruent): c for c in cells}
    x = np.arange(len(keys))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for off, congruent, colour in ((-0.2, True, "tab:blue"), (0.2, False, "tab:red")):
        got = [by.get((k, s, congruent)) or (by.get((k, s, None)) if congruent else None) for k, s in keys]
        for ax, value, ci, scale in ((axes[0], "latency_median", "latency_ci95", 1), (axes[1], "share_to_target",
                                                                                      "share_ci95", 100)):
            m = np.array([getattr(c, value) * scale if c else np.nan for c in got])
            lo = np.array([getattr(c, ci)[0] * scale if c else np.nan for c in got])
            hi = np.array([getattr(c, ci)[1] * scale if c else np.nan for c in got])
            ax.bar(x + off, np.nan_to_num(m), 0.4, color=colour, label="congruent" if congruent else "incongruent")
            ax.errorbar(x + off, m, _bars(m, lo, hi), fmt="none", ecolor="black", capsize=3)
    eff = {(e.kind, e.soa): e for e in effects}
    m = np.array([eff[k].median if k in eff else np.nan for k in keys])
    lo = np.array([eff[k].ci95[0] if k in eff else np.nan for k in keys])
    hi = np.array([eff[k].ci95[1] if k in eff else np.nan for k in keys])
    axes[2].bar(x, np.nan_to_num(m), 0.6, color="tab:gray")
    axes[2].errorbar(x, m, _bars(m, lo, hi), fmt="none", ecolor="black", capsize=3)
    axes[2].axhline(0, color="black", lw=0.8)
    for ax, label in zip(axes, ("latency to the target, median (steps) [95% CI]", "first saccades to the target (%)",
                                "cueing effect: incongruent - congruent (steps)"), strict=True):
        ax.set_xticks(x, [f"{k}\n{s} ms" for k, s in keys], fontsize=7)
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return str(save_figure(fig, path))
