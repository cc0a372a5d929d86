#!/usr/bin/env bash
# Issue 8: every fit benchmark at full size in one go (~8 min on one H100), results under $OUT.
#
#   bash bench/gpu_suite.sh            # on the device tool (it sets $OUT); torch must be importable
#   OUT=/tmp/suite SCALE=tiny bash bench/gpu_suite.sh   # the same pipeline at CPU size (~10 min on 2 cores)
#
# Each stage has its own time limit, so one slow stage cannot eat the others; every stage logs
# to $OUT/<stage>.log as it goes and writes $OUT/<stage>.json at its end. The summary at the end
# is the last lines of each stage's log (its table).
set -u
OUT=${OUT:-$(bash bench/results_dir.sh suite)}
SCALE=${SCALE:-full}
mkdir -p "$OUT"
cd "$(dirname "$0")/.."
PY=${PY:-python}
[ -x .venv/bin/python ] && [ -z "${PY_FORCE:-}" ] && [ "$SCALE" = tiny ] && PY=.venv/bin/python
export XLA_PYTHON_CLIENT_PREALLOCATE=false   # torch shares the card in torch_reference
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
export TORCHINDUCTOR_CACHE_DIR=${TORCHINDUCTOR_CACHE_DIR:-/tmp/inductor_cache}

if [ "$SCALE" = tiny ]; then
  FT="--px 32 --frames 8 --batches 512 --chunk 5 --repeats 2 --matmul-n 256 --copy-mb 8 --acc-steps 40 --acc-batch 512 --acc-frames 12 --acc-px 24 --width 64 --depth 3 --freqs 4"
  TR="--batch 512 --px 24 --frames 8 --steps 5 --repeats 2 --width 32 --depth 2 --freqs 3 --precisions float32"
  TQ="--frames 24 --px 32 --presets fast16k,paperfan --px-steps 400 --chunk 100 --batch 1024 --paper-epochs 20 --max-s 20"
  CS="--volunteers 1,2,4 --batches 1024,256 --steps 20 --chunk 10 --frames 6 --px 20 --width 32 --depth 2 --freqs 3"
  LIM_FT=400; LIM_TR=200; LIM_TQ=200; LIM_CS=200
else
  FT="--px 256 --frames 16 --batches 16384 --chunk 50 --repeats 3 --matmul-n 8192 --copy-mb 2048 --acc-steps 2000 --acc-batch 16384 --acc-frames 48 --acc-px 128"
  TR="--batch 65536 --px 256 --frames 16 --steps 50 --repeats 3 --precisions tensorfloat32,float32,bf16"
  TQ="--frames 300 --px 256 --presets paperfan,px16k,px16k_bf16,fast16k,paper --batch 16384 --px-steps 3000 --chunk 100 --max-s 15"
  CS="--volunteers 1,2,4,8,16 --batches 65536,4096 --steps 100 --chunk 50 --frames 32 --px 128"
  LIM_FT=${LIM_FT:-160}; LIM_TR=${LIM_TR:-100}; LIM_TQ=${LIM_TQ:-100}; LIM_CS=${LIM_CS:-90}
fi

stage() {  # name limit_s script args...
  local name=$1 lim=$2; shift 2
  local t0=$SECONDS
  echo "=== $name (limit ${lim}s) $(date +%T)"
  timeout -k 10 "$lim" $PY "$@" --json "$OUT/$name.json" > "$OUT/$name.log" 2>&1
  local rc=$?
  echo "$name rc=$rc ($((SECONDS - t0)) s)" | tee -a "$OUT/stages.txt"
}

nvidia-smi --query-gpu=name,clocks.sm,clocks.mem,power.limit,temperature.gpu --format=csv > "$OUT/gpu.txt" 2>&1 || true
$PY -c "import jax, sys; print(jax.__version__, jax.devices()); import torch; print('torch', torch.__version__, torch.cuda.is_available())" > "$OUT/env.txt" 2>&1
cat "$OUT/env.txt"
stage fit_throughput  "$LIM_FT" bench/fit_throughput.py $FT
stage torch_reference "$LIM_TR" bench/torch_reference.py $TR
stage time_to_quality "$LIM_TQ" bench/time_to_quality.py $TQ
stage cohort_scaling  "$LIM_CS" bench/cohort_scaling.py $CS

echo
echo "################ summary ($SCALE, total ${SECONDS}s) ################"
cat "$OUT/gpu.txt" 2>/dev/null | tail -1
cat "$OUT/stages.txt"
for s in fit_throughput torch_reference time_to_quality cohort_scaling; do
  echo; echo "--- $s"
  # the stage's final table (from its '== ' header on); a killed stage shows its last progress lines
  if grep -q '^== ' "$OUT/$s.log"; then sed -n '/^== /,$p' "$OUT/$s.log" | tail -28; else tail -8 "$OUT/$s.log"; fi
done
