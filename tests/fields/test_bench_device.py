"""`deixis bench fields --device D --device-batches ...`: the torch back end's batched rates, a GPU's figures.

Why a CPU test: scripts/gpu-bench.sh runs this on a CUDA machine this project is not always lent, so the path it
takes (engine, timing, the host's noise fill by the pool's threads) is run here on torch's CPU device, small.
"""

import pytest
import torch

from deixis_lab.fields.bench import bench


def test_the_device_batches_report_each_batch_beside_the_host_noise_fill():
    out = bench(["--device", "cpu", "--device-batches", "4,40", "--batch-steps", "8"])
    assert out["numpy"]["batch"] == 4 and out["numpy"]["float64_trial_steps_per_s"] > 0
    for batch in (4, 40):
        row = out["torch_cpu"][f"batch_{batch}"]
        assert row["float64_trial_steps_per_s"] > 0 and row["float32_host_noise_trial_steps_per_s"] > 0
        assert row["goal_met"] in (True, False)


def test_device_batches_need_a_device(capsys):
    with pytest.raises(SystemExit):
        bench(["--device-batches", "1000"])
    assert "needs --device" in capsys.readouterr().err


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device (scripts/gpu-bench.sh)")
def test_the_device_batches_run_on_cuda():
    out = bench(["--device", "cuda", "--device-batches", "1000", "--batch-steps", "8"])
    assert out["torch_cuda"]["batch_1000"]["float64_trial_steps_per_s"] > 0 and out["torch_cuda"]["name"]
