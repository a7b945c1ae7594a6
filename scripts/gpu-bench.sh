#!/usr/bin/env bash
# The field engine's torch back end on a CUDA device, ready for a machine that has one (not run on this project's
# CPU-only machine): trial-steps/s of the batched run at 1,000, 10,000 and 100,000 trials, float64 and float32,
# each beside the host's noise fill rate at that batch (numpy's per-trial streams, drawn by the pool's threads:
# what the device cannot pass) and the numpy engine's batch of 1,000 (goal on a GPU: 250,000 trial-steps/s);
# then the gpu test tier (the torch engine on CUDA against numpy, trial for trial). One JSON object.
# About 2-4 minutes on one GPU with 16 host cores (100,000 trials hold ~5 GB of host noise blocks, 4 GB on the GPU).
#
#   scripts/gpu-bench.sh                 # after scripts/setup.sh; the JSON also in build/gpu-bench/bench.json
#   DEIXIS_GPU_BATCHES="1000,10000" DEIXIS_GPU_STEPS=100 scripts/gpu-bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/deixis ] || scripts/setup.sh
.venv/bin/python -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 'gpu-bench: no CUDA device')"
out=build/gpu-bench
mkdir -p "$out"
.venv/bin/deixis bench fields --device cuda --device-batches "${DEIXIS_GPU_BATCHES:-1000,10000,100000}" \
  --batch-steps "${DEIXIS_GPU_STEPS:-50}" --json | tee "$out/bench.json"
.venv/bin/pytest -m gpu -q tests/fields
