#!/usr/bin/env bash
# XLA flags that might remove what bounds two GPU loops, each against XLA's defaults in one call:
#   source bench/device_env.sh .whl_gpu && bash bench/gpu_xla_flags.sh
# 1. Rollout (issue 4): MJX's Newton solver and its line search are lax.while_loops; on the GPU
#    each iteration's predicate goes to the host. "graphs" captures while loops and conditionals
#    in CUDA graphs (command buffers) so the predicate stays on the device; "hostloop" runs the
#    frame loop from Python (sim.robot.loop.run_host_loop), as the pipeline does on the CPU.
# 2. Fit step (issue 8): the SIREN's sine is a separate fusion after each cuBLAS gemm (its
#    activations go through HBM). "triton_any" lets XLA emit any gemm as a Triton fusion, which
#    can take the bias + sine epilogue into the gemm kernel.
set -u
OUT=${OUT:-$(bash bench/results_dir.sh xla_flags)}; mkdir -p "$OUT"
cd "$(dirname "$0")/.."
export JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache XLA_PYTHON_CLIENT_PREALLOCATE=false
GRAPHS="--xla_gpu_enable_command_buffer=+WHILE,+CONDITIONAL --xla_gpu_graph_min_graph_size=1"
TRITON="--xla_gpu_triton_gemm_any=true"
sim() { local name=$1 flags=$2; shift 2; local t0=$SECONDS
  XLA_FLAGS="$flags" timeout -k 5 "${LIM_SIM:-100}" python bench/sim_rollout.py --frames "${FRAMES:-100}" \
    --px 128 --volunteers 1 8 "$@" > "$OUT/sim_$name.log" 2>&1
  echo "sim_$name rc=$? $((SECONDS - t0)) s flags='$flags'" | tee -a "$OUT/stages.txt"
  grep '^{' "$OUT/sim_$name.log" | sed "s/^/sim_$name /" | tee -a "$OUT/summary.txt"; }
fit() { local name=$1 flags=$2; local t0=$SECONDS
  XLA_FLAGS="$flags" timeout -k 5 "${LIM_FIT:-90}" python bench/fit_throughput.py --batches "" --repeats 2 \
    --precisions tensorfloat32,model_bf16 --acc-steps 0 --matmul-n 4096 --copy-mb 256 \
    --json "$OUT/fit_$name.json" > "$OUT/fit_$name.log" 2>&1
  echo "fit_$name rc=$? $((SECONDS - t0)) s flags='$flags'" | tee -a "$OUT/stages.txt"
  grep -i -E "slice|precision|ceilings" "$OUT/fit_$name.log" | grep -v -i warp | sed "s/^/fit_$name /" | tee -a "$OUT/summary.txt"; }
# STAGES picks a subset, e.g. STAGES="sim_default sim_graphs"
STAGES=${STAGES:-sim_default sim_graphs sim_hostloop fit_default fit_triton_any}
want() { [[ " $STAGES " == *" $1 "* ]]; }
want sim_default && sim default ""
want sim_graphs && sim graphs "$GRAPHS"
want sim_hostloop && sim hostloop "" --host-loop on
want fit_default && fit default ""
want fit_triton_any && fit triton_any "$TRITON"
