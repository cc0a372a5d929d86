#!/usr/bin/env bash
# Source this first in every device-tool call: installs the carried wheels (a folder named in
# `carry`, default .whl_gpu) into /tmp/site and checks that the pipeline imports.
#   source bench/device_env.sh .whl_gpu || exit 1
# The GPU machine has JAX, Flax, optax, orbax, scipy and torch; the wheels bring hydra, mujoco/mjx,
# trimesh, scikit-image, matplotlib, nibabel (pymeshlab is too large to carry: mesh by cubes there).
WHEELS=${1:-.whl_gpu}
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site "$WHEELS"/*.whl \
  || { echo "device_env: wheel install failed"; return 1; }
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 MUJOCO_GL=egl XLA_PYTHON_CLIENT_PREALLOCATE=false
_chk=$(python3 -c "
import jax, flax, optax, orbax.checkpoint, scipy, skimage, matplotlib, hydra, mujoco, mujoco.mjx, trimesh
import inrjax.pipeline, sim.rollout, inrjax.mesh.cubes, inrjax.io.figures
print('device_env ok: jax', jax.__version__, jax.devices(), 'flax', flax.__version__, 'mujoco', mujoco.__version__)
" 2>&1) || { echo "$_chk" | tail -5; echo "device_env: import check failed"; return 1; }
echo "$_chk" | grep -v -i warp
