#!/usr/bin/env bash
# One device-tool call for the sim benchmarks (issues 3, 4) and the fit suite (issue 8), within the
# tool's 10-minute command limit and 8 returned files:
#   source bench/device_env.sh .whl_gpu && bash bench/gpu_benches.sh
# Returns $OUT/{sim_images.txt,sim_rollout.txt,suite.tgz,suite_summary.txt}.
set -u
OUT=${OUT:-$(bash bench/results_dir.sh benches)}; mkdir -p "$OUT"
cd "$(dirname "$0")/.."
export JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
nvidia-smi --query-gpu=name,clocks.sm,power.limit --format=csv
(timeout -k 5 ${LIM_SI:-60} python bench/sim_images.py --frames 64 --volunteers 8 --repeats 3 2>&1 | grep -v -i warp | tee "$OUT/sim_images.txt")
(timeout -k 5 ${LIM_ST:-90} python bench/sim_rollout.py --frames 600 --px 128 --volunteers 1 8 2>&1 | grep -v -i warp | tee "$OUT/sim_rollout.txt")
LIM_FT=${LIM_FT:-130} LIM_TR=${LIM_TR:-80} LIM_TQ=${LIM_TQ:-90} LIM_CS=${LIM_CS:-80} OUT=/tmp/suite \
  bash bench/gpu_suite.sh > "$OUT/suite_summary.txt" 2>&1
tar czf "$OUT/suite.tgz" -C /tmp suite
cat "$OUT/suite_summary.txt"
