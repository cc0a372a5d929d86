#!/usr/bin/env bash
# Issue 7 item 4 on the device tool: table1 with the paper preset (GPU fit), then the sim benches
# of issues 3/4. Meshes here are marching cubes (no pymeshlab wheel on the GPU machine); the
# paper meshing is redone on the CPU from the returned fields:
#   python -m experiments.rescore <dir> -- mesh.method=paper baseline.mesh_method=cubes
#   VOLS=v1 SCANS=free bash bench/gpu_table1.sh       (OUT set by the device tool)
# One cell per call since the sweeps cover the whole aneurysm (2026-12-14, b47a383): the paper schedule
# is 1000 epochs over 117-125 (free) or 189-206 (breath-hold) training slices, at ~2.1 ms a slice
# step (tf32, in-fan pixels, H100: docs/bench-history.md) ~4-7 min of fit, 1.1 ms in bf16 (2.3-3.7 min),
# plus the sweep's simulation (~1 min).
set -u
OUT=${OUT:-$(bash bench/results_dir.sh table1)}; VOLS=${VOLS:-v1,v2}; SCANS=${SCANS:-breath_hold,free}; T1_LIMIT=${T1_LIMIT:-420}
# NAME=table1_paper_learned EXTRA=sim.segmenter.kind=learned: the learned-mask row set (issue 11)
# The experiment sets lr 3e-5, a gradient-norm clip of 1.0, a cosine decay to 3e-7 and keeps the
# lowest-loss epoch (2026-12-15, 7c6a204: the loss falls to epoch 1000, no rise or spike at 256 px; run
# then as NAME=table1_paper_lr3e-5_clip1_cos_best EXTRA="... train.keep=best"). 2026-12-15 (b97717b) ran
# lr 1e-4 (EXTRA="train.lr=1e-4 train.grad_clip_norm=0 train.lr_final_factor=1 train.keep=last").
# 2026-12-16 (4059688) ran 2 mm slabs on all four cells and 4 mm on the free ones (docs/bench-history.md).
# 2026-12-16 (1b74aa3) ran all four on planes with RESAMPLE=3 (one breath-hold cell a call, T1_LIMIT=400;
# both free cells in one call, T1_LIMIT=480 RS_LIMIT=45); the experiment now sets
# sampling.supersample=3. Next: V1 free on 2 mm slabs at supersample=3 (its roughness, 0.429
# against compounding's 0.313, is the stripes between exhale bundles):
#   VOLS=v1 SCANS=free NAME=table1_paper_slab2_ss3 EXTRA=train.slab_mm=2.0
# Pass INRJAX_GIT_SHA=<local HEAD>: the device's .git is stale.
NAME=${NAME:-table1_paper}
CKPT=false; RESAMPLE=${RESAMPLE:-}; RS_LIMIT=${RS_LIMIT:-150}; [ -n "$RESAMPLE" ] && CKPT=true
mkdir -p "$OUT"
export XLA_PYTHON_CLIENT_PREALLOCATE=false PYTHONUNBUFFERED=1 MUJOCO_GL=egl JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
nvidia-smi --query-gpu=name,clocks.sm,power.limit --format=csv | tee "$OUT/gpu.txt"
# the fit's and the resampling's settings (a checkpoint is resumed only under the same data.*)
COMMON=(experiment=table1_paper mesh=cubes baseline.mesh_method=cubes progress=false sampling.write_nifti=false
        sampling.write_mha=false data.save_sweep=false cache_dir=/tmp/cache)
t0=$SECONDS
timeout -k 10 "$T1_LIMIT" python -m inrjax -m "${COMMON[@]}" "volunteer=$VOLS" "scan=$SCANS" "checkpoint=$CKPT" \
  "hydra.sweep.dir=$OUT/$NAME" ${EXTRA:-} > "$OUT/$NAME.log" 2>&1
echo "$NAME rc=$? $((SECONDS - t0)) s" | tee -a "$OUT/stages.txt"
# RESAMPLE=S: each fitted cell sampled again with sampling.supersample=S from its checkpoint (no
# training; the sweep comes from /tmp/cache, so it is the one that was fitted) into ${NAME}_ssS
if [ -n "$RESAMPLE" ]; then
  for cell in "$OUT/$NAME"/*/; do
    c=$(basename "$cell"); t1=$SECONDS
    read -r vol scan < <(python -c "from experiments.results import load_run; import sys
r = load_run(sys.argv[1]); print(r.volunteer, r.scan)" "$cell")
    timeout -k 10 "$RS_LIMIT" python -m inrjax "${COMMON[@]}" "volunteer=$vol" "scan=$scan" checkpoint=true \
      "resume_from=$cell" "hydra.run.dir=$OUT/${NAME}_ss$RESAMPLE/$c" ${EXTRA:-} "sampling.supersample=$RESAMPLE" \
      > "$OUT/${NAME}_ss$RESAMPLE.$c.log" 2>&1
    echo "${NAME}_ss$RESAMPLE/$c ($vol $scan) rc=$? $((SECONDS - t1)) s" | tee -a "$OUT/stages.txt"
  done
  cp "$OUT/$NAME/multirun.yaml" "$OUT/${NAME}_ss$RESAMPLE/" 2>/dev/null
fi
grep -v warp "$OUT/$NAME.log" | grep -E "^\s+(fit_seconds|final_loss|kept_|train_frames|frames|total_seconds|laplacian|assd|volume_change|diameter_error|dice)|Launching|#[0-9]" | tail -60
# one tarball per block, the logs in one more: the device tool returns at most 8 files of at most
# 16 MB (a cell is 1.4-2.1 MB without its checkpoints and STL/PLY meshes, redone by rescore)
for block in "$NAME" ${RESAMPLE:+"${NAME}_ss$RESAMPLE"}; do
  tar czf "$OUT/$block.tgz" --exclude=checkpoints --exclude='*.stl' --exclude='mesh*.ply' -C "$OUT" "$block"
  rm -rf "${OUT:?}/$block"
done
if [ "${SIM_BENCH:-1}" = 1 ]; then
  (timeout 80 python bench/sim_images.py --frames 64 --volunteers 8 --repeats 3 2>&1 | grep -v warp | tee "$OUT/sim_images.txt")
  (timeout 120 python bench/sim_rollout.py --frames 600 --px 128 --volunteers 1 8 2>&1 | grep -v warp | tee "$OUT/sim_rollout.txt")
fi
(cd "$OUT" && tar czf logs.tgz ./*.log && rm -f ./*.log)
cat "$OUT/stages.txt"
