"""The learned segmenter behind the interface of :mod:`sim.segmenter.emulated`, and its checkpoints.

``make_segment(cfg, ultrasound) -> segment(label_true, image, key, motion_speed_mm_s)``
loads a trained :mod:`sim.segmenter.unet` once (host I/O when the rollout is built) and returns a
pure function of the frame that closes over the parameters, so the robot loop calls the
network inside its jitted frame step and servos on its mask. ``label_true``, ``key`` and
the speed are ignored: the mask depends on the image alone.

A network sees pixels at the spacing it was trained at. A frame of another size but the
same fan geometry is resampled (bilinear) to the training size, segmented, and the aorta
probability resampled back; another fan geometry (depth, opening angle, probe radius) is
refused.

Checkpoint layout (an orbax composite checkpoint, one directory)::

    params/   the U-Net parameters (StandardSave)
    meta/     JSON: {"unet": UNetConfig fields, "ultrasound": UltrasoundConfig fields,
              "command": how it was made, "metrics": held-out numbers, ...}

The shipped checkpoint is ``sim/assets/segmenter_unet`` (see ``configs/train_segmenter.yaml``
for the command that made it).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp

from sim.imaging import ultrasound as us
from sim.segmenter.unet import UNetConfig, make_unet

# Orbax logs every save/restore at INFO through absl.
logging.getLogger("absl").setLevel(logging.WARNING)

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "assets" / "segmenter_unet"
_GEOMETRY_FIELDS = ("depth_mm", "opening_angle_rad", "radius_mm")


@dataclasses.dataclass(frozen=True)
class LearnedSegmenterConfig:
    """Static settings (hashable).

    Attributes:
      checkpoint: checkpoint directory; None = the shipped :data:`DEFAULT_CHECKPOINT`.
      threshold: aorta probability above which a pixel is aorta.
    """

    checkpoint: str | None = None
    threshold: float = 0.5

    @property
    def path(self) -> Path:
        return DEFAULT_CHECKPOINT if self.checkpoint is None else Path(self.checkpoint).expanduser().absolute()


class CheckpointError(FileNotFoundError):
    """A learned-segmenter checkpoint is missing or unreadable."""


def save(path: str | os.PathLike, params, unet: UNetConfig, ultrasound: us.UltrasoundConfig,
         extra: dict | None = None) -> Path:
    """Write ``params`` and their metadata to the directory ``path`` (replaced if present)."""
    path = Path(path).absolute()
    meta = {"unet": dataclasses.asdict(unet), "ultrasound": dataclasses.asdict(ultrasound), **(extra or {})}
    params = jax.tree_util.tree_map(np.asarray, params)
    ck = ocp.Checkpointer(ocp.CompositeCheckpointHandler())
    ck.save(path, args=ocp.args.Composite(params=ocp.args.StandardSave(params), meta=ocp.args.JsonSave(meta)),
            force=True)
    return path


def load(path: str | os.PathLike) -> tuple[UNetConfig, dict, dict]:
    """``(unet config, params, meta)`` of the checkpoint directory ``path``.

    Raises:
      CheckpointError: no such directory, or not a segmenter checkpoint written by :func:`save`.
    """
    path = Path(path).expanduser().absolute()
    hint = ("train one with `python -m inrjax.app.train_segmenter` (configs/train_segmenter.yaml) or "
            "pass sim.segmenter.checkpoint=<dir>; null means the shipped "
            f"{DEFAULT_CHECKPOINT}")
    if not path.is_dir():
        raise CheckpointError(f"learned segmenter checkpoint {path} does not exist; {hint}")
    ck = ocp.Checkpointer(ocp.CompositeCheckpointHandler())
    try:
        meta = ck.restore(path, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
        unet = UNetConfig.from_dict(meta["unet"])
        init, _ = make_unet(unet)
        like = jax.eval_shape(init, jax.random.PRNGKey(0))
        params = ck.restore(path, args=ocp.args.Composite(params=ocp.args.StandardRestore(like)))["params"]
    except Exception as e:  # orbax raises many kinds on missing or damaged files
        raise CheckpointError(f"{path} is not a readable learned segmenter checkpoint "
                              f"({type(e).__name__}: {str(e)[:300]}); {hint}") from e
    return unet, jax.tree_util.tree_map(np.asarray, params), meta


def _check_geometry(trained: dict, frame: us.UltrasoundConfig, path: Path) -> None:
    for f in _GEOMETRY_FIELDS:
        if not np.isclose(float(trained[f]), float(getattr(frame, f)), rtol=1e-4):
            raise ValueError(f"learned segmenter {path} was trained on frames with {f}={trained[f]}, "
                             f"the rollout images have {f}={getattr(frame, f)}: retrain it for this probe")


def make_probability(unet: UNetConfig, params, trained_size: tuple[int, int]):
    """``prob(image [H, W]) -> [H, W]`` aorta probability (0 outside the fan), pure.

    Frames of another size are resampled to ``trained_size`` (H, W) and back.
    """
    _, apply = make_unet(unet)

    def prob(image: jax.Array) -> jax.Array:
        image = jnp.asarray(image, jnp.float32)
        H, W = image.shape
        x = image if (H, W) == trained_size else jax.image.resize(image, trained_size, "linear")
        p = jax.nn.softmax(apply(params, x[None])[0], -1)[..., 1]
        p = p if (H, W) == trained_size else jax.image.resize(p, (H, W), "linear")
        return jnp.where(image > 0, p, 0.0)  # nothing outside the imaged fan

    return prob


def make_segment(cfg: LearnedSegmenterConfig, ultrasound: us.UltrasoundConfig):
    """``segment(label_true, image [H, W], key, motion_speed_mm_s) -> [H, W] int32`` mask
    (1 = aorta), the interface of :func:`sim.segmenter.emulated.segment` minus its static config."""
    unet, params, meta = load(cfg.path)
    _check_geometry(meta["ultrasound"], ultrasound, cfg.path)
    size = (int(meta["ultrasound"]["height_px"]), int(meta["ultrasound"]["width_px"]))
    prob = make_probability(unet, params, size)

    def segment(label_true, image, key, motion_speed_mm_s=0.0) -> jax.Array:
        del label_true, key, motion_speed_mm_s
        return (prob(image) > cfg.threshold).astype(jnp.int32)

    return segment
