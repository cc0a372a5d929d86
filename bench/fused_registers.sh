#!/usr/bin/env bash
# Issue 8: registers and spills of the fused Pallas SIREN kernels (Triton, via XLA) on the card.
# bench/fit_fused.py ran 1.7-1.95x slower than XLA (session 15) and its time rose with block rows
# and fell with warps, as a register-bound kernel's would. This reads the resource report: XLA
# dumps the PTX of every module it compiles (Triton kernels are linked into their module), and
# `ptxas -v` gives each entry function's registers, stack frame and spill bytes.
#   OUT=$OUT/regs bash bench/fused_registers.sh      (after `source bench/device_env.sh .whl_gpu`)
# Writes $OUT/fused_run.txt (the bench's own rows), $OUT/ptxas.txt (the whole report) and
# $OUT/registers.txt (one line per entry function: registers, spill stores/loads, stack).
# Session 16 (JAX 0.11.2, the xla_cuda13 plugin, H200): the dump held 1,026 files and no PTX (nor
# LLVM IR with --xla_gpu_dump_llvmir), and --xla_gpu_asm_extra_flags is not a flag of that XLA.
# So the launch attributes are read first from the profilers, where the card has them:
# Nsight Compute's launch__registers_per_thread, or Nsight Systems' CUDA trace (Reg/Trd column).
set -u
OUT=${OUT:-/tmp/fused_regs}; DUMP=/tmp/xla_dump_fused
ROWS=${ROWS:-16,64}; WARPS=${WARPS:-8}
rm -rf "$DUMP"; mkdir -p "$OUT"
PTXAS=$(command -v ptxas || true)
if [ -z "$PTXAS" ]; then  # pip's nvidia-cuda-nvcc (a jax[cuda] dependency) ships ptxas
  PTXAS=$(python3 -c "import nvidia.cuda_nvcc as m, os; print(os.path.join(list(m.__path__)[0], 'bin', 'ptxas'))" 2>/dev/null)
fi
[ -x "${PTXAS:-}" ] || PTXAS=$(find / -name ptxas -type f -perm -u+x 2>/dev/null | head -1)
echo "ptxas: ${PTXAS:-none} $("${PTXAS:-false}" --version 2>/dev/null | tail -1)" | tee "$OUT/registers.txt"
BENCH="bench/fit_fused.py --dtypes bfloat16 --block-rows $ROWS --num-warps $WARPS --steps 2 --repeats 1 --no-xla"
NCU=$(command -v ncu || ls /usr/local/cuda/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
NSYS=$(command -v nsys || ls /usr/local/cuda/bin/nsys /opt/nvidia/nsight-systems/*/bin/nsys 2>/dev/null | head -1)
echo "ncu: ${NCU:-none}  nsys: ${NSYS:-none}" | tee -a "$OUT/registers.txt"
if [ -n "${NCU:-}" ]; then
  timeout -k 5 "${LIM_NCU:-120}" "$NCU" --kernel-name regex:sine_dense --launch-count 8 --metrics \
    launch__registers_per_thread,launch__block_size,launch__shared_mem_per_block_static,launch__shared_mem_per_block_dynamic,launch__occupancy_limit_registers,launch__occupancy_limit_shared_mem,launch__occupancy_per_block_size,sm__warps_active.avg.pct_of_peak_sustained_active \
    python3 $BENCH > "$OUT/ncu.txt" 2>&1
  echo "ncu rc=$?" | tee -a "$OUT/registers.txt"
  grep -E "sine_dense|launch__|sm__warps|ERR|rror" "$OUT/ncu.txt" | head -60 | tee -a "$OUT/registers.txt"
fi
if [ -n "${NSYS:-}" ] && ! grep -q "launch__registers_per_thread" "$OUT/registers.txt"; then
  timeout -k 5 "${LIM_NSYS:-120}" "$NSYS" profile -t cuda -o /tmp/fused_prof --force-overwrite true python3 $BENCH > "$OUT/nsys.txt" 2>&1
  "$NSYS" stats -r cuda_gpu_trace -f csv /tmp/fused_prof.nsys-rep 2>/dev/null | grep -E "Reg/Trd|sine_dense" | head -12 | tee -a "$OUT/registers.txt"
fi
[ "${PTX:-1}" = 1 ] || exit 0
XLA_FLAGS="--xla_dump_to=$DUMP" timeout -k 5 "${LIM_RUN:-150}" python3 bench/fit_fused.py --dtypes bfloat16 \
  --block-rows "$ROWS" --num-warps "$WARPS" --steps 5 --repeats 1 > "$OUT/fused_run.txt" 2>&1
echo "fit_fused rc=$? ($(ls "$DUMP" 2>/dev/null | wc -l) dump files, $(ls "$DUMP"/*.ptx 2>/dev/null | wc -l) ptx)" | tee -a "$OUT/registers.txt"
: > "$OUT/ptxas.txt"
for f in "$DUMP"/*.ptx; do
  [ -e "$f" ] || continue
  arch=$(grep -m1 '^\.target' "$f" | awk '{print $2}' | tr -d ',')
  echo "=== $(basename "$f") ($arch)" >> "$OUT/ptxas.txt"
  timeout 60 "$PTXAS" -v -arch="${arch:-sm_90a}" "$f" -o /dev/null >> "$OUT/ptxas.txt" 2>&1
done
# ptxas prints, per entry: "Compiling entry function 'NAME'", then "N bytes stack frame, N bytes
# spill stores, N bytes spill loads", then "Used N registers"
awk '/Compiling entry function/ {split($0, a, "'"'"'"); name = a[2]}
     /bytes stack frame/ {stack = $1; st = $5; ld = $9}
     /Used [0-9]+ registers/ {for (i = 1; i <= NF; i++) if ($i == "Used") r = $(i + 1);
       printf "%-70s regs %4s  spill st %6s ld %6s  stack %6s\n", substr(name, 1, 70), r, st, ld, stack}' \
  "$OUT/ptxas.txt" | sort -k3,3nr | uniq | tee -a "$OUT/registers.txt" | head -40
grep -v -i warp "$OUT/fused_run.txt" | tail -8
