#!/usr/bin/env bash
# All GPU checks in one command, for the device tool's GPU machine, within 8 minutes:
#   1. the machine's versions and the headline (SPHERIC 2 at dp = 0.02 m, 6 s, mDBC);
#   2. the CPU/GPU parity tests of tests/cuda_sim, on the real device (SPH_CUDA_TESTS=1);
#   3. the rest of bench/gpu_benchmark.py, each part started only while time is left.
# Each part runs under its own time limit and tees to $OUT (default /tmp) as it goes, so a
# part cut off keeps what it printed. The packages that machine's Python lacks travel as wheels
# in .whl/ (scripts/gpu_wheels.sh; README, "GPU backend").
#   GPU_CHECK_TINY=1 NUMBA_ENABLE_CUDASIM=1 bench/gpu_check.sh   # dry run, minute sizes
# GPU_CHECK_BUDGET_S (default 460) is the whole check's time: about half for the headline, a
# quarter for the parity tests, the rest for the rest. A fresh machine compiles every kernel
# first; the simulator's dry run (tests/engine/test_gpu_image.py) gives itself more.
set -uo pipefail
cd "$(dirname "$0")/.."
export PYTHONUNBUFFERED=1 PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
PY=${PY:-python3}
out=${OUT:-/tmp}
site=${GPU_CHECK_SITE:-/tmp/site} wheels=${GPU_CHECK_WHEELS:-.whl}
if [ -d "$wheels" ]; then
  "$PY" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target "$site" "$wheels"/*.whl || exit 1
  export PYTHONPATH="$site:$PYTHONPATH"
fi
tiny=() tests=()
if [ "${GPU_CHECK_TINY:-0}" = 1 ]; then
  tiny=(--tiny)
  tests=(-k "guards or dbc_gpu_backend")   # the simulator runs a Python thread per particle
fi
budget=${GPU_CHECK_BUDGET_S:-460}
start=$SECONDS
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null \
  | tee "$out/nvidia_smi.txt"
failed=()
timeout $((budget * 52 / 100)) "$PY" bench/gpu_benchmark.py --part headline \
  --record "$out/headline.json" "${tiny[@]}" 2>&1 | tee "$out/headline.log" || failed+=(headline)
timeout $((budget * 26 / 100)) env SPH_CUDA_TESTS=1 "$PY" -m pytest -q -p no:cacheprovider \
  tests/cuda_sim "${tests[@]}" 2>&1 | tee "$out/parity.log" || failed+=(parity)
left=$((budget - (SECONDS - start)))
timeout "$((left > 10 ? left : 10))" "$PY" bench/gpu_benchmark.py --part rest \
  --record "$out/headline.json" --deadline-s "$((left > 70 ? left - 60 : 10))" "${tiny[@]}" \
  2>&1 | tee "$out/gpu_benchmark.log" || failed+=(rest)
echo "gpu_check: $((SECONDS - start)) s${failed[*]:+; failed or cut off: ${failed[*]}}"
[ ${#failed[@]} -eq 0 ]
