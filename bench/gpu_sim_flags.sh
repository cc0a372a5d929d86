#!/usr/bin/env bash
# Issue 4 on the device tool: is the GPU rollout bound by host syncs of XLA's while loops (MJX's
# Newton solver and line search are lax.while_loops: each iteration's predicate goes to the host)?
# Runs sim_throughput (1 and 8 volunteers, a short sweep) with XLA's defaults and with while loops
# and conditionals captured in CUDA graphs (command buffers, predicate evaluated on the device).
#   source bench/device_env.sh .whl_gpu && bash bench/gpu_sim_flags.sh
set -u
OUT=${OUT:-/tmp/gpu_sim_flags}; mkdir -p "$OUT"
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-100}
run() { local name=$1 flags=$2; local t0=$SECONDS
  XLA_FLAGS="$flags" timeout -k 5 "${LIM:-100}" python bench/sim_throughput.py --frames "$FRAMES" --px 128 \
    --volunteers 1 8 > "$OUT/$name.log" 2>&1
  echo "$name rc=$? $((SECONDS - t0)) s flags='$flags'" | tee -a "$OUT/stages.txt"
  grep '^{' "$OUT/$name.log" | sed "s/^/$name /" | tee -a "$OUT/sim_flags.txt"; }
run default ""
run graphs "--xla_gpu_enable_command_buffer=+WHILE,+CONDITIONAL --xla_gpu_graph_min_graph_size=1"
