"""cueing_fit: the joint fit's losses, its `--only`, its CMA-ES search, and its objective on a tiny real run."""

import json
import math

import pytest

from deixis_fields.spec import ModelSpec
from deixis_lab.cueing import fit as cueing_fit
from deixis_lab.cueing.fit import ONLY, Objective
from deixis_lab.cueing.study import CueCell, CueEffect
from deixis_lab.fields import calibration

SCORES = {"scenario_loss": 0.25, "cue_loss": 1.5, "latency_loss": 0.5, "structure_loss": 0.0}


@pytest.mark.parametrize(("only", "expected"), [("scenarios", 0.25), ("cueing", 2.0), ("both", 0.25 + 2 * 2.0)])
def test_only_selects_the_loss_the_fit_minimises(only, expected):
    assert Objective(4, 0, weight=2.0, only=only).value(SCORES) == expected


def test_only_refuses_an_unknown_constraint():
    with pytest.raises(ValueError, match="only must be one of"):
        Objective(4, 0, only="neither")


def _effect(kind, soa, median):
    return CueEffect(kind, soa, 10, median, (median - 50, median + 50), median)


def _alone(soa, latency):
    return CueCell("none", soa, None, 10, 0, 10, 10, 1.0, (0.7, 1.0), latency, (latency - 20, latency + 20), latency)


def test_the_cueing_losses_are_zero_on_the_infants_pattern_and_grow_off_it():
    met = [_effect("dynamic", 100, 80.0), _effect("static", 100, 5.0), _effect("against", 100, -5.0)]
    assert cueing_fit.cue_loss(met) == 0.0
    assert cueing_fit.cue_loss([_effect("dynamic", 100, 30.0), *met[1:]]) == pytest.approx(0.5)
    assert cueing_fit.cue_loss([met[0], _effect("static", 100, 80.0), met[2]]) > 0.8
    assert cueing_fit.latency_loss([_alone(100, 420.0), _alone(500, 300.0)]) == 0.0
    assert cueing_fit.latency_loss([_alone(100, 1000.0)]) == pytest.approx(math.log(2.0) ** 2)
    ok = {"edge": -1.5, "flow": -1.2, "against": -1.0, "both": 4.0}
    assert cueing_fit.structure_loss(ok) == 0.0
    assert cueing_fit.structure_loss({**ok, "edge": 0.5}) == pytest.approx(1.0)


def _fake_scores(self, model):
    """A cheap stand-in for the simulations: the losses a function of c_pa, the scenario figures fixed."""
    c_pa = model.params()["c_pa"]
    out = {k: {"median": t, "saccades": 1.0, "ball": 1.0} for k, t in calibration.TARGETS.items()}
    return {**out, "cueing": {"dynamic_100": {"effect": 70.0, "ci95": [10.0, 130.0], "pairs": 8}},
            "target_alone": {"100": 420.0}, "peaks": {}, "latency_loss": 0.0, "structure_loss": 0.0,
            "scenario_loss": (c_pa - 2.0) ** 2, "cue_loss": (c_pa - 5.0) ** 2}


@pytest.mark.parametrize("only", ONLY)
def test_the_cma_fit_ends_with_every_loss_of_its_best_whichever_it_minimised(only, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(Objective, "scores", _fake_scores)
    log = tmp_path / "fit.jsonl"
    args = ["--only", only, "--generations", "3", "--popsize", "4", "--trials", "2", "--log", str(log)]
    assert cueing_fit.main(args) == 0
    out = json.loads(capsys.readouterr().out)
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 1 + 3 * 4 and rows[0]["generation"] == 0  # the start, then 3 generations of 4
    objective = Objective(2, 100, only=only)
    assert out["only"] == only and out["loss"] == min(objective.value(r["scores"]) for r in rows)
    assert out["loss"] == objective.value(out)  # the best's own losses, side by side
    assert out["paper_order"] and all(s["off"] == 0 for s in out["scenarios"].values())
    start = ModelSpec.load("cueing").params()
    assert all(m["start"] == start[k] for k, m in out["moved"].items())
    assert set(out["moved"]) <= set(cueing_fit.FREE) and set(out["params"]) == set(cueing_fit.FREE)
    for k, (lo, hi) in cueing_fit.FREE.items():  # every candidate inside the bounds
        assert all(lo * (1 - 1e-9) <= r["params"][k] <= hi * (1 + 1e-9) for r in rows)
    again = cueing_fit.summary_of_log(log, only, trials=2, seed=100)  # a fit stopped early: its log's best
    assert again["loss"] == out["loss"] and again["params"] == out["params"] and again["candidates"] == len(rows)
    if only != "scenarios":  # the cueing loss's optimum (c_pa = 5) is inside c_pa's bounds: CMA-ES moves to it
        assert abs(out["params"]["c_pa"] - 5.0) < abs(start["c_pa"] - 5.0)


@pytest.mark.slow
def test_the_objective_scores_a_tiny_real_run():
    """Two trials a cell and a scenario through the real simulations: every loss and figure is there."""
    objective = Objective(2, 100)
    value, s = objective(ModelSpec.load("cueing"))
    assert math.isfinite(value) and value == objective.value(s) and objective.best is not None
    assert set(s["cueing"]) == {f"{k}_{soa}" for k in ("dynamic", "static", "against") for soa in (100, 500)}
    assert set(s["target_alone"]) == {"100", "500"} and set(s["peaks"]) == {"edge", "flow", "against", "both"}
    assert s["structure_loss"] == 0.0  # the shipped model's edge and flow are sub-threshold alone, not together
    assert all(k in s for k in calibration.TARGETS)


def test_the_fit_on_an_executor_scores_the_same_candidates_and_a_rerun_resumes_from_its_stream(monkeypatch, tmp_path):
    from deixis_fields.executor import Executor

    calls: list[float] = []

    def counted(self, model):
        calls.append(model.params()["c_pa"])
        return _fake_scores(self, model)

    monkeypatch.setattr(Objective, "scores", counted)

    def fit(log, executor=None, stream=None):
        model = ModelSpec.load("cueing")
        best = cueing_fit.search(model, Objective(2, 100), 2, 3, log, executor=executor, stream=stream)
        return best, [{k: v for k, v in json.loads(line).items() if k != "wall_s"}
                      for line in log.read_text().splitlines()]

    plain = fit(tmp_path / "a.jsonl")
    stream = tmp_path / "s.jsonl"
    with Executor() as ex:
        assert fit(tmp_path / "b.jsonl", ex, stream) == plain
    n = len(calls)
    assert n == 2 * len(plain[1]) and len(stream.read_text().splitlines()) == 1 + len(plain[1])
    with Executor() as ex:  # the same fit again: every generation's candidates come from the stream
        assert fit(tmp_path / "c.jsonl", ex, stream) == plain
    assert len(calls) == n
