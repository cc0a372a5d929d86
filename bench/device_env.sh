#!/usr/bin/env bash
# Source this first in every device-tool call: installs the carried wheels (a folder named in
# `carry`, default .whl_gpu) into /tmp/site and checks that the pipeline imports.
#   source bench/device_env.sh .whl_gpu || exit 1
# The GPU machine has JAX, Flax, optax, orbax, scipy and torch; the wheels bring hydra, mujoco/mjx,
# trimesh, scikit-image, matplotlib, nibabel (pymeshlab is too large to carry: mesh by cubes there).
# Build .whl_gpu (git-ignored via .git/info/exclude, ~54 MB; the device tool carries 64 MB at most).
# Pin mujoco, mujoco-mjx and omegaconf to what this machine's venv resolved (mujoco 4.1 needs a
# mujoco-core 4.1 that has no cp312 wheel here; hydra-core 1.3 needs omegaconf < 2.4), and build
# antlr4 4.9.3 (sdist only) into a wheel:
#   python3 -m pip download --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
#     --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
#     --platform manylinux2014_x86_64 -d .whl_gpu hydra-core omegaconf==2.3.1 tqdm \
#     mujoco==4.0.1 mujoco-core==4.0.1 mujoco-mjx==3.17.0 glfw trimesh scikit-image matplotlib contourpy \
#     cycler fonttools kiwisolver pyparsing python-dateutil imageio lazy_loader tifffile manifold3d nibabel \
#     packaging
#   python3 -m pip wheel --no-deps -w .whl_gpu antlr4-python3-runtime==4.9.3
# (mujoco-studio and pyopengl are not imported by the pipeline; pillow and networkx are there.)
# fonttools (6.7 MB) is downloaded for matplotlib but kept out of .whl_gpu: only matplotlib's PDF/PS
# backends and dviread import it, and with results/bench/ the working tree would pass the 64 MiB
# the device tool carries (2026-12-15, 0ad4b95). Keep it aside, e.g. in .whl_spare/.
WHEELS=${1:-.whl_gpu}
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site "$WHEELS"/*.whl \
  || { echo "device_env: wheel install failed"; return 1; }
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 MUJOCO_GL=egl XLA_PYTHON_CLIENT_PREALLOCATE=false
_chk=$(python3 -c "
import jax, flax, optax, orbax.checkpoint, scipy, skimage, matplotlib, hydra, mujoco, mujoco.mjx, trimesh
import inrjax.app.run, sim.robot.rollout, inrjax.mesh.cubes, inrjax.io.figures
print('device_env ok: jax', jax.__version__, jax.devices(), 'flax', flax.__version__, 'mujoco', mujoco.__version__)
" 2>&1) || { echo "$_chk" | tail -5; echo "device_env: import check failed"; return 1; }
echo "$_chk" | grep -v -i warp
