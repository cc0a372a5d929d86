#!/usr/bin/env bash
# What the first GPU call (2026-12-14, docs/bench-history.md) did not reach, in ~4 min of one device call:
#   source bench/device_env.sh .whl_gpu && bash bench/gpu_followup.sh
# 1. sim_images with 8 frames per volunteer (is vmapping over volunteers near-linear where one
#    volunteer does not fill the card?); 2. the precision accuracy fits of fit_throughput (no
#    throughput part); 3. time to quality of the pixel-batch presets; 4. cohort scaling at 4,096.
set -u
OUT=${OUT:-$(bash bench/results_dir.sh followup)}; mkdir -p "$OUT"
cd "$(dirname "$0")/.."
export JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache XLA_PYTHON_CLIENT_PREALLOCATE=false
run() { local name=$1 lim=$2; shift 2; local t0=$SECONDS
  timeout -k 5 "$lim" python "$@" > "$OUT/$name.log" 2>&1; echo "$name rc=$? $((SECONDS - t0)) s" | tee -a "$OUT/stages.txt"; }
STAGES=${STAGES:-sim_images_8f fit_accuracy time_to_quality cohort_4096}  # a subset: STAGES="..."
want() { [[ " $STAGES " == *" $1 "* ]]; }
nvidia-smi --query-gpu=name,clocks.sm,power.limit --format=csv > "$OUT/gpu.txt" 2>&1
want sim_images_8f && run sim_images_8f ${LIM_SI:-40} bench/sim_images.py --frames 8 --volunteers 8 --repeats 3
want fit_accuracy && run fit_accuracy ${LIM_FA:-110} bench/fit_throughput.py --no-slice --batches 16384 --repeats 1 --chunk 20 \
  --precisions float32,tensorfloat32,model_bf16 --matmul-n 4096 --copy-mb 256 --acc-steps 2000 --acc-batch 16384 \
  --acc-frames 48 --acc-px 128 --json "$OUT/fit_accuracy.json"
want time_to_quality && run time_to_quality ${LIM_TQ:-100} bench/time_to_quality.py --frames 300 --px 256 --presets paperfan,px16k,px16k_bf16,fast16k \
  --batch 16384 --px-steps 3000 --chunk 100 --max-s 15 --json "$OUT/time_to_quality.json"
# issue 4: robot-loop frame time against physics substeps (dt) and solver iterations; issue 3: one
# frame per volunteer per call (the robot loop's granularity), 256 px
want sim_substeps && run sim_substeps ${LIM_SS:-200} bench/sim_rollout.py --frames 100 --px 128 --volunteers 8 \
  --host-loop off --timesteps ${SS_DT:-0.002 0.004 0.01}
want sim_solver && run sim_solver ${LIM_SV:-60} bench/sim_rollout.py --frames 100 --px 128 --volunteers 8 \
  --host-loop off --timesteps 0.004 --solver-iterations 4 --ls-iterations 8
# issue 4's last missing number: 1, 8, 32 volunteers' 60 s sweeps at sim=fast_physics's 4 ms step
want sim_cohort && run sim_cohort ${LIM_SC:-150} bench/sim_rollout.py --frames 600 --px 128 --volunteers 1 8 32 \
  --host-loop off --timesteps 0.004
want sim_images_1f && run sim_images_1f ${LIM_I1:-60} bench/sim_images.py --frames 1 --volunteers 8 --repeats 20
# issue 3: which stage of a frame grows with the volunteers, and the aorta sdf over its 32 nearest segments
want sim_stages && run sim_stages ${LIM_ST:-110} bench/sim_images_stages.py --volunteers 8 --repeats 20
want sim_images_1f_k32 && run sim_images_1f_k32 ${LIM_I1:-60} bench/sim_images.py --frames 1 --volunteers 8 --repeats 20 \
  --sdf-segments 32
# issue 8: where a paper-model step spends its time (step taken apart; optimised HLO of the step kept)
want fit_parts && run fit_parts ${LIM_FP:-150} bench/fit_step_parts.py --hlo "$OUT/fit_step_hlo" --json "$OUT/fit_parts.json"
# issue 8: the fused Pallas SIREN layer (inrjax/inr/fused_siren.py) against XLA, bf16 paper-model step
want fit_fused && run fit_fused ${LIM_FF:-130} bench/fit_fused.py --dtypes bfloat16 --block-rows 64,128 --num-warps 4,8 \
  --repeats 3 --json "$OUT/fit_fused.json"
want cohort_4096 && run cohort_4096 ${LIM_CS:-50} bench/cohort_scaling.py --volunteers 1,8 --batches 4096 --steps 100 --chunk 50 \
  --frames 32 --px 128 --json "$OUT/cohort_4096.json"
for f in stages sim_images_8f fit_accuracy time_to_quality cohort_4096 sim_substeps sim_solver sim_cohort sim_images_1f sim_stages sim_images_1f_k32 fit_parts fit_fused; do echo "--- $f"; [ -e "$OUT/$f.log" ] || [ -e "$OUT/$f.txt" ] && grep -v -i warp "$OUT/$f".* | tail -14; done
