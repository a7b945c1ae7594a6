"""The torch back end: the same trials as numpy (same noise, same saccades), on the CPU here."""

import json
import math

import numpy as np
import pytest

from deixis_fields import Simulator, build
from deixis_fields.simulator.backends.torch_backend import torch_device
from deixis_fields.spec import ModelSpec, ProtocolSpec, Stimulus
from deixis_fields.trial import TrialSetup, run_condition
from deixis_runtime.cli import main

torch = pytest.importorskip("torch")
STIMULI = [Stimulus("object", -2 * math.pi / 3), Stimulus("edge", -math.pi / 6), Stimulus("flow", -math.pi / 6),
           Stimulus("gaze_drive", 0.0, 4.0)]


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch_device("cpu", 1)
    yield
    torch.set_num_threads(before)


def _pair(n_trials=6, **kw):
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    out = []
    for extra in ({}, {"backend": "torch", "device": "cpu"}):
        eng = Simulator(build(model, saccade=protocols.saccade(), **kw), [5] * n_trials, first_saccade=False, **extra)
        eng.set_stimuli(STIMULI)
        out.append(eng)
    return out


def test_torch_cpu_float64_gives_the_numpy_trials_across_noise_blocks_and_saccades():
    np_eng, t_eng = _pair()
    steps = np_eng.noise.C * 3 + 17  # several noise blocks, not a whole number of them
    ev_np, ev_t = np_eng.step(steps), t_eng.step(steps)
    assert [(e.trial, e.onset, e.offset) for e in ev_np] == [(e.trial, e.onset, e.offset) for e in ev_t]
    assert sum(e.offset is not None for e in ev_np) >= 3  # the comparison covered real saccades and resets
    np.testing.assert_allclose(t_eng.u, np_eng.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(t_eng.landing, np_eng.landing, atol=1e-9)
    assert t_eng.activations(2)["a"] == pytest.approx(np_eng.activations(2)["a"], abs=1e-9)


def test_torch_live_parameter_change_and_float32_follow_numpy():
    np_eng, t_eng = _pair(3)
    for eng in (np_eng, t_eng):
        eng.step(100)
        eng.set_param("c_pa", 4.0)
        eng.step(150)
    np.testing.assert_allclose(t_eng.u, np_eng.u, atol=1e-9)
    np32, t32 = _pair(3, dtype=np.float32)
    np32.step(200), t32.step(200)
    assert t32.u.dtype == np.float32
    np.testing.assert_allclose(t32.u, np32.u, atol=2e-3)


def test_run_condition_on_torch_drops_finished_trials_and_matches_numpy():
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    a = run_condition(TrialSetup(model, protocols, 2, batch=8), "congruent", 8)
    b = run_condition(TrialSetup(model, protocols, 2, batch=8, device="cpu"), "congruent", 8)
    assert (a.onset > 0).all()
    np.testing.assert_array_equal(a.onset, b.onset)
    np.testing.assert_array_equal(a.offset, b.offset)
    np.testing.assert_allclose(a.landing, b.landing, atol=1e-9)


def test_an_unusable_device_is_refused_with_the_reason(capsys):
    with pytest.raises(ValueError, match="only cpu and cuda"):
        torch_device("meta")
    with pytest.raises(ValueError, match="not a torch device"):
        torch_device("gpu0")
    with pytest.raises(ValueError, match="threads"):
        torch_device("cpu", 0)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            torch_device("cuda")
        assert main(["fields", "simulate", "--protocol", "object", "--trials", "2", "--device", "cuda",
                     "--no-progress"]) == 2
        assert "--device" in capsys.readouterr().err


def _numpy_and_torch(capsys, trials: int, device: str) -> tuple[dict, dict]:
    """`fields simulate --json` of the congruent protocol on numpy, then on the torch back end on `device`."""
    argv = ["fields", "simulate", "--protocol", "congruent", "--trials", str(trials), "--seed", "1", "--json",
            "--no-progress"]
    assert main(argv) == 0
    on_numpy = json.loads(capsys.readouterr().out)
    assert main([*argv, "--device", device]) == 0
    return on_numpy, json.loads(capsys.readouterr().out)


def test_simulate_on_the_torch_cpu_device_prints_the_numpy_figures(capsys):
    on_numpy, on_torch = _numpy_and_torch(capsys, 4, "cpu")
    for key in ("onset_median", "onset_mean", "rt_mean", "accuracy", "trials"):  # steps: exactly the same
        assert on_torch[key] == on_numpy[key]
    assert on_torch["landing"]["mean"] == pytest.approx(on_numpy["landing"]["mean"], abs=1e-9)  # rounding only


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device (scripts/gpu-bench.sh)")
def test_the_torch_engine_on_cuda_gives_the_numpy_trials(capsys):
    """The same onsets as numpy, on the GPU (float64): what scripts/gpu-bench.sh runs on a machine with one."""
    on_numpy, on_cuda = _numpy_and_torch(capsys, 8, "cuda")
    assert on_cuda["trials"] == on_numpy["trials"] and on_cuda["onset_median"] == on_numpy["onset_median"]
