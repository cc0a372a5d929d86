#!/usr/bin/env bash
# Issue 38, step 1: the paper step as k micro-batches (train.micro_batches), timed against k = 1 in the same
# process on the same card, with the accuracy fit at k = 1 and 8, and PyTorch's step for the ratios.
#
#   source bench/device_env.sh .whl_gpu && bash bench/gpu_micro_batch.sh     # on the device tool ($OUT set)
set -u
OUT=${OUT:-/tmp/micro}
mkdir -p "$OUT"
cd "$(dirname "$0")/.."
export XLA_PYTHON_CLIENT_PREALLOCATE=false JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
nvidia-smi --query-gpu=name,clocks.sm,clocks.max.sm,power.limit --format=csv > "$OUT/gpu.txt" 2>&1
echo "=== micro-batch throughput $(date +%T)"
timeout -k 10 ${LIM_MB:-330} python bench/fit_throughput.py --px 256 --frames 16 --batches "" --kinds slicefan \
  --micro 1,2,4,8,16 --precisions tensorfloat32,model_bf16 --matmul-n 8192 --copy-mb 2048 --repeats 3 \
  --acc-steps 2000 --acc-batch 16384 --acc-frames 48 --acc-px 128 --acc-micro 1,8 \
  --json "$OUT/micro.json" > "$OUT/micro.log" 2>&1; echo "rc $?"
tail -25 "$OUT/micro.log"
echo "=== torch reference $(date +%T)"
timeout -k 10 ${LIM_TR:-150} python bench/torch_reference.py --batch 65536 --px 256 --frames 16 --steps 50 --repeats 3 \
  --precisions tensorfloat32,bf16 --json "$OUT/torch.json" > "$OUT/torch.log" 2>&1; echo "rc $?"
tail -15 "$OUT/torch.log"
