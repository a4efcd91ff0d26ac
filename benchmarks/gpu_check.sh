#!/usr/bin/env bash
# The checks that need a GPU, as one short run from the repository root (about 5-8 minutes on one H100,
# most of it compilation): the CUDA tests, then the throughput table on CUDA for the state agents
# (eager, compiled, CUDA graphs, bf16) and the pixel agent. Usage: bash benchmarks/gpu_check.sh [PYTHON]
# With OUT set, the logs are also written there.
set -uo pipefail
PY=${1:-python}
OUT=${OUT:-/tmp}
export MUJOCO_GL=egl PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
$PY -c "import torch; print('torch', torch.__version__, 'cuda', torch.version.cuda, torch.cuda.get_device_name(0))"
$PY -m pytest -q -m gpu tests/test_gpu.py tests/test_buffer.py 2>&1 | tee "$OUT/gpu_tests.log" | tail -15
$PY -m benchmarks.throughput --device cuda --nets 4x512 3x256 --modes default eager compile graphs bf16 \
    --windows 5 --window-updates 20 2>&1 | tee "$OUT/gpu_state.log" | grep -v Warning
$PY -m benchmarks.throughput --device cuda --no-state --pixels --pixel-batches 256 --modes eager bf16 \
    --windows 3 --window-updates 10 2>&1 | tee "$OUT/gpu_pixels.log" | grep -v Warning
