#!/usr/bin/env bash
# Issue 35's experiment correct_world on the device tool: one process per volunteer (in parallel:
# the 16 cores mesh while the GPU fits), each running the four breathing modes, then gating and the
# non-rigid model with the pose refinement. Only the runs' records come back (metrics, configs,
# histories, logs): meshes, volumes and figures are deleted as they appear.
#   source bench/device_env.sh .whl_gpu && VOLS="v1 v2 h1 h2 h3 h4 h5" bash bench/gpu_correct_world.sh
# Pass INRJAX_GIT_SHA=<local HEAD>: the device's .git is stale.
set -u
OUT=${OUT:-$(bash bench/results_dir.sh correct_world)}; VOLS=${VOLS:-v1 v2 h1 h2 h3 h4 h5}; LIMIT=${LIMIT:-540}
mkdir -p "$OUT/correct_world"
export XLA_PYTHON_CLIENT_PREALLOCATE=false PYTHONUNBUFFERED=1 MUJOCO_GL=egl JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
nvidia-smi --query-gpu=name,clocks.sm,power.limit --format=csv | tee "$OUT/gpu.txt"
COMMON=(experiment=correct_world progress=false sampling.write_nifti=false sampling.write_mha=false
        sampling.write_npz=false data.save_sweep=false checkpoint=false cache_dir=/tmp/cache)
prune() { find "$OUT" \( -name '*.ply' -o -name '*.stl' -o -name '*.mha' -o -name '*.nii.gz' -o -name '*.npz' \
          -o -name '*.png' \) -delete 2>/dev/null; }
( while sleep 10; do prune; done ) & PRUNER=$!
t0=$SECONDS
for v in $VOLS; do
  ( timeout -k 10 "$LIMIT" python -m inrjax -m "${COMMON[@]}" "volunteer=$v" \
      breathing=exhale,motion_nonrigid,motion,motion_nonrigid_oracle "hydra.sweep.dir=$OUT/correct_world/modes_$v" \
      > "$OUT/modes_$v.log" 2>&1
    echo "modes_$v rc=$? $((SECONDS - t0)) s" >> "$OUT/stages.txt"
    timeout -k 10 $((LIMIT - (SECONDS - t0))) python -m inrjax -m "${COMMON[@]}" "volunteer=$v" \
      breathing=exhale,motion_nonrigid inr.pose_refine.enabled=true "hydra.sweep.dir=$OUT/correct_world/pose_$v" \
      > "$OUT/pose_$v.log" 2>&1
    echo "pose_$v rc=$? $((SECONDS - t0)) s" >> "$OUT/stages.txt" ) &
done
wait $(jobs -p | grep -v "^$PRUNER$") 2>/dev/null
kill $PRUNER 2>/dev/null; prune
cat "$OUT/stages.txt"; find "$OUT/correct_world" -name metrics.json | wc -l
