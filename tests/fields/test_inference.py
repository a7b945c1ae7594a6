"""The simulation-based inference of the paper model's parameters (lab/deixis_lab/fields/inference.py): the prior's box,
censoring, the simulator's trials against run_condition's, the cache's resume, contraction; the real NPE on a
tiny budget in the slow tier."""

import argparse
import json
import math

import numpy as np
import pytest

from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup, run_condition
from deixis_lab.fields import inference
from deixis_lab.fields.inference import (
    FREE,
    SCENARIOS,
    Simulator,
    contraction,
    distribution_features,
    draw_theta,
    log_bounds,
    prior_box,
    simulate,
    single_features,
)


@pytest.fixture(scope="module")
def protocols():
    return ProtocolSpec.load("paper")


def test_the_prior_is_a_factor_either_way_of_the_calibrated_values_and_the_model_takes_its_corners():
    model = ModelSpec.load("paper")
    box = prior_box(model, FREE, 2.0)
    assert list(box) == list(FREE)
    for k, (lo, hi) in box.items():
        assert lo == pytest.approx(model.params()[k] / 2) and hi == pytest.approx(model.params()[k] * 2)
        for v in (lo, hi):
            model.set_param(k, v)  # inside every range the parameter's keys put on it
    lo, hi = log_bounds(box)
    draws = np.array([draw_theta(box, 0, i) for i in range(200)])
    assert ((draws >= lo) & (draws <= hi)).all()
    assert np.array_equal(draw_theta(box, 0, 5), draws[5]) and not np.array_equal(draws[5], draw_theta(box, 1, 5))


def test_a_trial_without_a_saccade_is_censored_at_the_window():
    x = single_features(np.array([551, -1, 807]), 3000)
    assert x == pytest.approx(np.log([551, 3000, 807]))
    d = distribution_features([np.array([100, 200, 300, -1]), np.array([50, 50, 50, 50])], 3000)
    assert d[0] == pytest.approx(math.log(250)) and d[1] == pytest.approx(math.log1p(np.percentile(
        [100, 200, 300, 3000], 75) - 175)) and d[2] == 0.75
    assert d[3:] == pytest.approx([math.log(50), 0.0, 1.0])


def test_the_simulators_trial_is_run_conditions_trial_of_the_same_seed_and_values(protocols):
    model = ModelSpec.load("paper")
    sim = Simulator(model, protocols, seed=3)
    sim.set({"c_ra_exc": 40.0})
    got = sim.onset("congruent", 4)
    model.set_param("c_ra_exc", 40.0)
    assert got == run_condition(TrialSetup(model, protocols, 3, batch=1), "congruent", 1, first=4).onset[0]
    assert ModelSpec.load("paper").params()["c_ra_exc"] == 33.0  # the shipped model is left alone
    assert sim.onset("congruent", 4) == got  # reseeding the reused engine replays the trial


class _Stub:
    """A simulator whose x is a function of theta and i: the cache's bookkeeping without trials."""

    def __init__(self) -> None:
        self.calls: list[int] = []

    def single(self, params: dict, i: int) -> np.ndarray:
        self.calls.append(i)
        return np.array([sum(params.values()), i, 0.0])


def test_the_cache_resumes_where_it_stopped_and_refuses_other_settings(tmp_path):
    box = prior_box(ModelSpec.load("paper"), ("c_pa", "tau_r"))
    cache, stub = tmp_path / "sims.jsonl", _Stub()
    t1, x1, _ = simulate(stub, box, 3, "single", 1, 0, cache)  # type: ignore[arg-type]
    t2, x2, _ = simulate(stub, box, 5, "single", 1, 0, cache)  # type: ignore[arg-type]
    assert stub.calls == [0, 1, 2, 3, 4] and np.array_equal(t2[:3], t1) and np.array_equal(x2[:3], x1)
    t3, _, _ = simulate(_Stub(), box, 5, "single", 1, 0, None)  # type: ignore[arg-type]
    assert np.allclose(t3, t2)  # the same draws without a cache
    assert len(cache.read_text().splitlines()) == 6 and json.loads(cache.read_text().splitlines()[0])["seed"] == 0
    with pytest.raises(SystemExit, match="other settings"):
        simulate(_Stub(), box, 5, "single", 1, 1, cache)  # type: ignore[arg-type]


def test_contraction_is_zero_for_the_prior_and_near_one_for_a_point():
    box = {"a": (1.0, math.e), "b": (1.0, math.e**2)}
    rng = np.random.default_rng(0)
    prior = rng.uniform([0.0, 0.0], [1.0, 2.0], size=(20000, 2))
    assert contraction(prior, box) == pytest.approx([0.0, 0.0], abs=0.03)
    assert (contraction(0.5 + 0.01 * rng.standard_normal((1000, 2)), box) > 0.99).all()
    assert [inference.verdict(c) for c in (0.7, 0.3, 0.1)] == ["pinned", "partly", "free"]


def test_deixis_fields_infer_is_registered():
    from deixis_fields.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["fields", "infer", "--simulations", "7", "--summary", "distribution", "--trials", "4"])
    assert (args.simulations, args.summary, args.trials, args.func) == (7, "distribution", 4, inference.main)


@pytest.mark.slow
def test_npe_on_a_tiny_budget_gives_a_posterior_inside_the_prior(tmp_path):
    pytest.importorskip("sbi")
    ap = argparse.ArgumentParser()
    inference.add_parser(ap.add_subparsers())
    args = ap.parse_args(["infer", "--simulations", "40", "--held-out", "4", "--samples", "300",
                          "--cache", str(tmp_path / "s.jsonl"), "--plot", str(tmp_path / "pair.png")])
    out = inference.run(args)
    assert out["simulations"] == 40 and out["trained_on"] == 36 and set(out["posterior"]) == set(FREE)
    for k, d in out["posterior"].items():
        lo, hi = d["prior"]
        assert lo <= d["q05"] <= d["median"] <= d["q95"] <= hi, k
        assert d["contraction"] <= 1.0 and d["verdict"] in ("pinned", "partly", "free")
    assert out["observed"] == dict(zip(SCENARIOS, (551.0, 284.0, 807.0), strict=True))
    assert (tmp_path / "pair.png").stat().st_size > 10_000


def test_rejection_keeps_the_simulations_nearest_the_observation():
    rng = np.random.default_rng(1)
    theta = rng.uniform(0, 1, size=(400, 2))
    x = np.column_stack([theta[:, 0], rng.standard_normal(400)])  # x says theta[0] and nothing of theta[1]
    kept = inference.rejection(theta, x, np.array([0.5, 0.0]))
    assert len(kept) == 20 and np.abs(kept[:, 0] - 0.5).max() < 0.15
    box = {"a": (1.0, math.e), "b": (1.0, math.e)}
    c = contraction(kept, box)
    assert c[0] > 0.8 and c[1] < c[0]
