"""The executor (deixis_fields/executor.py): chunks of trials give the run's own trials, a stream file resumes an
interrupted run and refuses another run's, and a local Ray gives the same sweep and the same calibration scores
as this process (slow: Ray's start is ~10 s on these cores)."""

import dataclasses
import json

import numpy as np
import pytest

from deixis_fields.executor import (
    Executor,
    StreamMismatch,
    Task,
    read_stream,
    run_condition_on,
    run_header,
    trial_tasks,
)
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup, run_condition
from deixis_lab.fields.sweep import sweep

OBJECTS, POINTINGS = [-2 * np.pi / 3], [None, -np.pi / 6]


@pytest.fixture(scope="module")
def setup():
    return TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=5, batch=4)


def _same(a, b):
    for k in ("onset", "offset"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    for k in ("amplitude", "landing"):
        assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), k


def test_chunks_of_trials_are_the_runs_own_trials(setup):
    whole = run_condition(setup, "congruent", 7)
    with Executor() as ex:
        chunked = run_condition_on(ex, setup, "congruent", 7, chunk=3)
    _same(whole, chunked)
    assert chunked.t_max == whole.t_max and chunked.noise_method == whole.noise_method


def test_a_sweep_on_the_executor_is_the_sweep(setup):
    plain = sweep(setup, OBJECTS, POINTINGS, 5)
    with Executor() as ex:
        assert sweep(setup, OBJECTS, POINTINGS, 5, executor=ex, chunk=2) == plain


def _square(x):
    return x * x


class Stop(Exception):
    pass


def test_a_stream_resumes_where_the_run_stopped(tmp_path):
    path, header = tmp_path / "run.jsonl", {"what": "squares"}
    tasks = [Task(f"t{i}", (i,), size=2) for i in range(6)]
    seen = []

    def stop_after_three(n):
        seen.append(n)
        if len(seen) == 3:
            raise Stop

    with pytest.raises(Stop):
        Executor().map(_square, tasks, path, header, stop_after_three)
    assert len(read_stream(path, header)) == 3
    calls = []

    def counted(x):
        calls.append(x)
        return x * x

    done = []
    assert Executor().map(counted, tasks, path, header, done.append) == [i * i for i in range(6)]
    assert calls == [3, 4, 5] and sum(done) == 12  # progress counts the resumed tasks too
    assert Executor().map(counted, tasks, path, header) == [i * i for i in range(6)] and calls == [3, 4, 5]


def test_a_torn_last_line_is_dropped_and_another_runs_file_refused(tmp_path):
    path, header = tmp_path / "run.jsonl", {"what": "squares"}
    Executor().map(_square, [Task("a", (2,)), Task("b", (3,))], path, header)
    with path.open("a") as f:
        f.write('{"key": "c", "resu')  # killed while writing
    assert read_stream(path, header) == {"a": 4, "b": 9}
    assert path.read_text().endswith("\n")
    assert Executor().map(_square, [Task("c", (4,))], path, header) == [16]
    assert [json.loads(line).get("key") for line in path.read_text().splitlines()] == [None, "a", "b", "c"]
    with pytest.raises(StreamMismatch, match="another run"):
        Executor().map(_square, [Task("a", (2,))], path, {"what": "cubes"})
    (tmp_path / "other.txt").write_text("hello\n")
    with pytest.raises(StreamMismatch, match="not a stream file"):
        read_stream(tmp_path / "other.txt", header)


def test_the_header_tells_a_changed_parameter_or_seed(setup):
    base = run_header(setup, trials=5)
    other_seed = run_header(dataclasses.replace(setup, seed=6), trials=5)
    model = ModelSpec.load("paper")
    model.set_param("c_pa", 3.0)
    other_param = run_header(dataclasses.replace(setup, model=model), trials=5)
    assert base != other_seed and base != other_param and base == run_header(setup, trials=5)
    assert json.loads(json.dumps(base)) == base


def test_chunk_keys_name_the_trials(setup):
    tasks = trial_tasks(setup, "object", 10, 4)
    assert [t.key for t in tasks] == ["object|0", "object|4", "object|8"] and [t.size for t in tasks] == [4, 4, 2]
    with pytest.raises(ValueError):
        trial_tasks(setup, "object", 10, 0)


@pytest.mark.slow
@pytest.mark.system
def test_a_sweep_on_a_local_ray_is_the_sweep(setup, tmp_path):
    pytest.importorskip("ray", reason="ray: the lab extra (scripts/setup.sh installs it)")
    plain = sweep(setup, OBJECTS, POINTINGS, 5)
    from deixis_lab.fields.calibration import evaluate, evaluate_many

    b = ModelSpec.load("paper")
    b.set_param("c_pa", 3.5)
    with Executor("local", num_cpus=2) as ex:
        assert ex.cpus() == 2
        assert sweep(setup, OBJECTS, POINTINGS, 5, executor=ex, chunk=2, stream=tmp_path / "s.jsonl") == plain
        scored = evaluate_many([setup.model, b], setup.protocols, 2, 100, ex, chunk=1)  # a fit's generation
        from deixis_fields.spec import ProtocolSpec
        from deixis_lab.cueing.study import run_cueing

        cue = ModelSpec.load("paper", variant="7"), ProtocolSpec.load("cueing")
        kw = dict(kinds=("none", "static"), soas=(500,))
        assert run_cueing(*cue, 3, 1, **kw, executor=ex, chunk=2) == run_cueing(*cue, 3, 1, **kw)
    assert scored == [evaluate(m, setup.protocols, 2, 100) for m in (setup.model, b)]
    assert len(read_stream(tmp_path / "s.jsonl", run_header(
        setup, what="sweep", template="congruent", objects=OBJECTS, pointing=POINTINGS, trials=5, chunk=2))) == 6


def test_simulate_streams_its_chunks_and_a_rerun_resumes(tmp_path, capsys):
    from deixis_runtime.cli import main

    base = ["fields", "simulate", "--protocol", "congruent", "--trials", "4", "--seed", "2", "--json",
            "--no-progress"]
    assert main(base) == 0
    plain = json.loads(capsys.readouterr().out)
    stream = tmp_path / "sim.jsonl"
    assert main([*base, "--chunk", "3", "--stream", str(stream)]) == 0
    streamed = json.loads(capsys.readouterr().out)
    assert streamed.pop("executor")["tasks_by_node"] == {"here": 2} and streamed == plain
    lines = stream.read_text()
    assert main([*base, "--chunk", "3", "--stream", str(stream)]) == 0  # all there: nothing runs
    again = json.loads(capsys.readouterr().out)
    assert again.pop("executor")["tasks_by_node"] == {} and again == plain and stream.read_text() == lines
    assert main([*base[:-3], "3", "--json", "--no-progress", "--chunk", "3", "--stream", str(stream)]) == 2
    assert "another run" in capsys.readouterr().err


def test_batch_one_reuses_its_engine_and_gives_the_batchs_trials(setup):
    one = dataclasses.replace(setup, batch=1)
    for name in ("object", "incongruent"):  # trials that stop at their saccade, and ones that run to the end
        _same(run_condition(setup, name, 3, t_max=600), run_condition(one, name, 3, t_max=600))


def test_an_address_where_no_ray_listens_fails_at_once():
    pytest.importorskip("ray", reason="ray: the lab extra (scripts/setup.sh installs it)")
    from deixis_fields.executor import RayUnreachable

    with pytest.raises(RayUnreachable, match=r"no Ray cluster at 127\.0\.0\.1:1"):
        Executor("127.0.0.1:1")


def test_simulate_and_sweep_map_the_executor_s_errors_to_one_pair_of_exit_codes(tmp_path, capsys):
    """Both commands run their trials through cli.on_executor: a stream of another run is exit 2 and one line."""
    from deixis_runtime.cli import main

    stream = tmp_path / "other.jsonl"
    stream.write_text('{"header": {"what": "something else"}}\n')
    for argv in (["simulate", "--protocol", "object", "--trials", "2"],
                 ["sweep", "--objects=-2*pi/3", "--pointing=none", "--trials", "2"]):
        assert main(["fields", *argv, "--no-progress", "--stream", str(stream)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"deixis fields {argv[0]}: --stream ") and len(err.splitlines()) == 1
