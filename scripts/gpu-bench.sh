#!/usr/bin/env bash
# The field engine's torch back end on a CUDA device, ready for a machine that has one: trial-steps/s of the
# batched run at 1,000 to 100,000 trials (the numpy engine's CPU figure beside it, batch 1,000), then the gpu
# test tier (the torch engine on CUDA against numpy, trial for trial). Prints one JSON object per batch size.
#
#   scripts/gpu-bench.sh                 # after scripts/setup.sh; results to build/gpu-bench/*.json
#   DEIXIS_GPU_BATCHES="1000 10000" scripts/gpu-bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/deixis ] || scripts/setup.sh
.venv/bin/python -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 'gpu-bench: no CUDA device')"
out=build/gpu-bench
mkdir -p "$out"
for batch in ${DEIXIS_GPU_BATCHES:-1000 10000 100000}; do
  .venv/bin/deixis bench fields --device cuda --batch "$batch" --batch-steps 200 --steps 2000 --repeats 2 --json \
    | tee "$out/batch-$batch.json"
done
.venv/bin/pytest -m gpu -q tests/fields
