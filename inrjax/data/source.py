"""The ``data`` stage: the sweep named by the config, with whatever truth comes with it.

:class:`DataConfig` is the ``data`` config group's schema. ``kind=sim`` (the simulated robot)
is run by the application (:mod:`inrjax.app.simulate`): the core does not import the simulator.
"""

from __future__ import annotations

import dataclasses

from inrjax import settings
from inrjax.data import synthetic, temporal
from inrjax.data.frames import read_frame_folder, read_masks
from inrjax.data.sweeps import load_sweep
from inrjax.types import Sweep, Truth

KINDS = ("synthetic", "npz", "plus", "frames", "sim")


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """Where the sweep comes from.

    Attributes:
      kind: ``synthetic`` (analytic tube), ``npz`` (a saved Sweep), ``plus`` (PLUS sequence
        + config XML), ``frames`` (a folder of frames and poses, :mod:`inrjax.data.frames`) or ``sim``
        (the simulated robot + volunteer).
      path, plus_config: the file (``npz``, ``plus``) or folder (``frames``), and the PLUS config XML
        (``plus``: ImageToProbe, and the fan and clip rectangle the INR trains within).
      probe: ``frames``: the probe YAML (a path, or a shipped one's name, e.g. ``ultranerf_synthetic``);
        None: ``probe.yaml`` in the folder.
      masks: labels: ``plus``, a second sequence file or a folder of label images, one a frame;
        ``frames``, a folder or stack (default: the folder's ``masks*``). Pixels > 0 are the vessel.
      time_offset_s: the images' time against the poses', s: frame ``i`` (stamped ``t_i``) takes the pose
        at ``t_i + time_offset_s``, interpolated between tracker samples (SLERP, linear); frames whose
        time falls outside the tracked span are marked invalid (:mod:`inrjax.data.temporal`).
      estimate_time_offset: estimate the offset from the data (:func:`inrjax.data.temporal.estimate_time_offset`)
        and report it in ``metrics.json`` (it is not applied: set ``time_offset_s`` to use it).
      num_frames, width_px, height_px, length_mm, radius_mm, breathing_mm, breathing_period_s,
        breathing_w, frame_rate_hz: ``synthetic``: the tube sweep (``breathing_w`` ``[3]``: the
        tube's motion per mm of skin motion).
      holdout_every: every k-th training-eligible frame is held out for evaluation (0: none).
      save_sweep: ``sim``: also write the simulated sweep into the run directory (``sweep.npz``).
    """

    kind: str = "synthetic"
    path: str | None = None
    plus_config: str | None = None
    probe: str | None = None
    masks: str | None = None
    time_offset_s: float = 0.0
    estimate_time_offset: bool = False
    num_frames: int = 48
    width_px: int = 64
    height_px: int = 64
    length_mm: float = 96.0
    radius_mm: float = 10.0
    breathing_mm: float = 0.0
    breathing_period_s: float = 4.0
    breathing_w: tuple[float, float, float] = (0.0, 0.0, 1.0)
    frame_rate_hz: float = 10.0
    holdout_every: int = 4
    save_sweep: bool = True

    def __post_init__(self):
        object.__setattr__(self, "breathing_w", tuple(float(x) for x in self.breathing_w))
        settings.one_of("data.kind", self.kind, KINDS)
        settings.integer_at_least("data.holdout_every", self.holdout_every, 0)
        for key in ("num_frames", "width_px", "height_px"):
            settings.integer_at_least(f"data.{key}", getattr(self, key), 2)
        for key in ("length_mm", "radius_mm", "breathing_period_s", "frame_rate_hz"):
            settings.positive(f"data.{key}", getattr(self, key))
        settings.at_least("data.breathing_mm", self.breathing_mm, 0.0)
        if not abs(self.time_offset_s) <= 2.0:
            raise settings.SettingError(f"data.time_offset_s={self.time_offset_s}: expected a finite offset of at "
                                        "most 2 s (tracker-to-video latencies are tens of ms)")
        if self.masks is not None and self.kind not in ("plus", "frames"):
            raise settings.SettingError(f"data.masks applies to data=plus and data=frames, not data={self.kind}")


def load_data(cfg: DataConfig) -> tuple[Sweep, Truth]:
    """The sweep of ``cfg`` (``synthetic``, ``npz``, ``plus`` or ``frames``) and its truth (the tube's only),
    its images shifted by ``time_offset_s`` against its poses."""
    sweep, truth = _read(cfg)
    return (temporal.shift_images(sweep, cfg.time_offset_s) if cfg.time_offset_s else sweep), truth


def _read(cfg: DataConfig) -> tuple[Sweep, Truth]:
    if cfg.kind == "synthetic":
        geom = synthetic.default_geometry(cfg.width_px, cfg.height_px)
        phantom = synthetic.TubePhantom(radius_mm=cfg.radius_mm)
        sweep, phantom = synthetic.tube_sweep(
            num_frames=cfg.num_frames, length_mm=cfg.length_mm, geometry=geom, phantom=phantom,
            frame_rate_hz=cfg.frame_rate_hz, breathing_mm=cfg.breathing_mm,
            breathing_period_s=cfg.breathing_period_s, motion_w=cfg.breathing_w,
        )
        return sweep.validate(), Truth(radius_mm=cfg.radius_mm, phantom=phantom, sdf=phantom.signed_distance,
                                       max_diameter_mm=2 * cfg.radius_mm, motion_w=list(cfg.breathing_w))
    if cfg.kind == "npz":
        if not cfg.path:
            raise settings.SettingError("data.path is required for data=npz")
        return load_sweep(cfg.path), Truth()
    if cfg.kind == "plus":
        from inrjax.data.plus import read_plus_sweep

        if not cfg.path:
            raise settings.SettingError("data.path (a PLUS .igs.mha/.seq.mha/.seq.nrrd) is required for data=plus")
        sweep = read_plus_sweep(cfg.path, cfg.plus_config)
        if cfg.masks is not None:
            sweep = sweep.replace(labels=read_masks(cfg.masks, sweep.frames.shape))
        return sweep, Truth()
    if cfg.kind == "frames":
        if not cfg.path:
            raise settings.SettingError("data.path (a folder of frames and poses) is required for data=frames")
        return read_frame_folder(cfg.path, cfg.probe, cfg.masks), Truth()
    raise settings.SettingError(f"data.kind={cfg.kind!r}: the simulator's sweeps are loaded by inrjax.app.simulate")

