"""The calibration on the executor: a generation's candidates scored at once give `evaluate`'s numbers, CMA-ES
logs what the (1+1)-ES logged (plus the generation), and a fit rerun on its stream file replays its chunks."""

import json

import pytest

from deixis_fields.executor import Executor, read_stream
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_lab.fields import calibration
from deixis_lab.fields.calibration import FREE, evaluate, evaluate_many, loss, search_cma


@pytest.fixture(scope="module")
def protocols():
    return ProtocolSpec.load("paper")


def test_candidates_scored_together_are_scored_as_one_at_a_time(protocols):
    a, b = ModelSpec.load("paper"), ModelSpec.load("paper")
    b.set_param("c_pa", 3.5)
    with Executor() as ex:
        together = evaluate_many([a, b], protocols, 2, 100, ex, chunk=1)
    assert together == [evaluate(a, protocols, 2, 100), evaluate(b, protocols, 2, 100)]


def test_cma_logs_every_candidate_and_a_rerun_replays_its_stream(protocols, tmp_path, monkeypatch):
    pytest.importorskip("cma", reason="cma: the lab extra (scripts/setup.sh installs it)")
    free = {k: FREE[k] for k in ("c_pa", "tau_r")}
    model = ModelSpec.load("paper")
    best = search_cma(model, protocols, 3, 1, 100, tmp_path / "fit.jsonl", rng_seed=3, free=free, popsize=2,
                      stream=tmp_path / "chunks.jsonl")
    lines = [json.loads(x) for x in (tmp_path / "fit.jsonl").read_text().splitlines()]
    assert [x["iter"] for x in lines] == list(range(3)) and [x["generation"] for x in lines] == [0, 1, 1]
    assert all(x["loss"] == pytest.approx(loss(x["scores"])) for x in lines)
    assert min(lines, key=lambda x: x["loss"])["params"] == best
    assert all(free[k][0] <= v <= free[k][1] for x in lines for k, v in x["params"].items())
    assert {k: model.params()[k] for k in free} == best
    assert len(read_stream(tmp_path / "chunks.jsonl", json.loads(
        (tmp_path / "chunks.jsonl").read_text().splitlines()[0])["run"])) == 3 * 3  # 3 candidates, 3 scenarios

    ran = []
    monkeypatch.setattr(calibration, "run_trials", lambda *a: ran.append(a))  # a replay runs no trial
    again = search_cma(ModelSpec.load("paper"), protocols, 3, 1, 100, tmp_path / "fit2.jsonl", rng_seed=3,
                       free=free, popsize=2, stream=tmp_path / "chunks.jsonl")
    assert again == best and not ran
    assert [json.loads(x)["loss"] for x in (tmp_path / "fit2.jsonl").read_text().splitlines()] == \
        [x["loss"] for x in lines]
