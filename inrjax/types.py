"""Core data types of inrjax: probe geometry, tracked sweeps, cohorts, meshes.

Units and frames follow DESIGN.md: lengths in mm, time in s, angles in rad.
Transforms are 4x4 homogeneous matrices named ``A_T_B`` (maps points in frame B
to frame A). Frames: ``W`` world, ``E`` flange, ``P`` probe tip, ``I`` image
(pixel coordinates ``(u, v, 0, 1)`` with ``u`` the column and ``v`` the row).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import numpy as np

from inrjax.data.validation import SweepError, validate_sweep

ProbeKind = Literal["convex", "linear"]

UINT8_SCALE = 255.0  # uint8 grey level -> [0, 1]


@dataclasses.dataclass(frozen=True)
class ProbeGeometry:
    """Geometry of a scan-converted ultrasound image.

    Attributes:
      kind: ``"convex"`` (fan, paper eq. 2) or ``"linear"`` (rectangle).
      width_px, height_px: image size W x H in pixels.
      depth_mm: imaging depth d below the transducer surface, mm.
      opening_angle_rad: convex only, fan opening angle theta, rad.
      radius_mm: convex only, probe (transducer arc) radius r, mm.
      width_mm: linear only, aperture width, mm.
    """

    kind: ProbeKind
    width_px: int
    height_px: int
    depth_mm: float
    opening_angle_rad: float = 0.0
    radius_mm: float = 0.0
    width_mm: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("convex", "linear"):
            raise SweepError(f"geometry.kind must be 'convex' or 'linear', got {self.kind!r}")
        if self.width_px < 2 or self.height_px < 2:
            raise SweepError(
                f"geometry.width_px/height_px must be >= 2, got {self.width_px}x{self.height_px}"
            )
        if not self.depth_mm > 0:
            raise SweepError(f"geometry.depth_mm must be > 0, got {self.depth_mm}")
        if self.kind == "convex":
            if not 0 < self.opening_angle_rad < np.pi:
                raise SweepError(
                    f"geometry.opening_angle_rad must be in (0, pi), got {self.opening_angle_rad}"
                )
            if not self.radius_mm > 0:
                raise SweepError(f"geometry.radius_mm must be > 0, got {self.radius_mm}")
        elif not self.width_mm > 0:
            raise SweepError(f"geometry.width_mm must be > 0 for a linear probe, got {self.width_mm}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ProbeGeometry":
        return cls(**d)


@dataclasses.dataclass
class Sweep:
    """One tracked ultrasound sweep.

    Attributes:
      frames: ``[N, H, W]`` float32 intensities in [0, 1] (uint8 is accepted and scaled on load).
      labels: ``[N, H, W]`` int32 class labels, 0 = background, < ``num_classes``.
      W_T_I: ``[N, 4, 4]`` float64, image pixel ``(u, v, 0, 1)`` -> world mm.
      P_T_I: ``[4, 4]`` float64 calibration, image pixel -> probe mm (may scale).
      timestamps: ``[N]`` float64 seconds, strictly increasing.
      valid: ``[N]`` bool, frames usable at all (tracking OK, image OK).
      geometry: the probe geometry the frames were made with.
      num_classes: M, number of label classes (background included).
      trajectory: optional ``[N, 3]`` probe-tip position in W, mm.
      force: optional ``[N]`` contact force along the probe axis, N.
      button: optional ``[N]`` bool, breath-hold button pressed.
      pixel_mask: optional ``[H, W]`` bool, the pixels that carry data (a PLUS config's fan and clip
        rectangle); None: the probe geometry's fan (:func:`inrjax.data.calibration.data_mask`).
      metadata: free-form JSON-serialisable dict (volunteer id, source file, ...).
    """

    frames: np.ndarray
    labels: np.ndarray
    W_T_I: np.ndarray
    P_T_I: np.ndarray
    timestamps: np.ndarray
    valid: np.ndarray
    geometry: ProbeGeometry
    num_classes: int = 2
    trajectory: np.ndarray | None = None
    force: np.ndarray | None = None
    button: np.ndarray | None = None
    pixel_mask: np.ndarray | None = None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        # uint8 grey levels (a PLUS or PNG recording, a user's npz) become [0, 1] on load;
        # metadata["intensity_scale"] = 255 undoes it exactly (round(frames * 255)).
        if getattr(self.frames, "dtype", None) == np.uint8:
            self.frames = np.asarray(self.frames).astype(np.float32) / np.float32(UINT8_SCALE)
            self.metadata = {**self.metadata, "intensity_scale": UINT8_SCALE}

    @property
    def num_frames(self) -> int:
        return int(self.frames.shape[0])

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.frames.shape[1]), int(self.frames.shape[2])

    @property
    def W_T_P(self) -> np.ndarray:
        """``[N, 4, 4]`` rigid probe poses, ``W_T_I @ inv(P_T_I)``."""
        return self.W_T_I @ np.linalg.inv(self.P_T_I)

    def replace(self, **changes: Any) -> "Sweep":
        return dataclasses.replace(self, **changes)

    def select(self, index: np.ndarray) -> "Sweep":
        """A sweep of the frames at ``index`` (int indices or bool mask), in order."""
        idx = np.asarray(index)
        if idx.dtype == bool:
            idx = np.flatnonzero(idx)
        opt = lambda a: None if a is None else a[idx]  # noqa: E731
        return self.replace(
            frames=self.frames[idx], labels=self.labels[idx], W_T_I=self.W_T_I[idx],
            timestamps=self.timestamps[idx], valid=self.valid[idx],
            trajectory=opt(self.trajectory), force=opt(self.force), button=opt(self.button),
        )

    def validate(self, *, require_labels: bool = True) -> "Sweep":
        """Check every field; raise :class:`SweepError` naming frame and field.

        Args:
          require_labels: if True, a sweep whose labels are all background is rejected.
        Returns:
          ``self``, so calls chain.
        """
        validate_sweep(self, require_labels=require_labels)
        return self


@dataclasses.dataclass
class Truth:
    """What the simulator knows and a real sweep does not (fields None where unknown).

    Attributes:
      radius_mm: the analytic tube's radius, mm.
      phantom: the simulated volunteer (or tube) the sweep was made of.
      sdf: callable, world points ``[..., 3]`` mm -> signed distance to the aorta wall, mm.
      max_diameter_mm: the aneurysm's true maximum diameter, mm.
      motion_w: ``[3]`` anatomy displacement per mm of skin breathing displacement, world frame.
      W_T_I: ``[N, 4, 4]`` float64 the frames' true poses (pixel -> world mm), where tracking
        errors were simulated (the sweep holds the recorded ones).
      breathing_map: callable ``(points_w [B, 3] mm, t_s [B] s from the sweep's first frame) ->
        [B, 3]``, JAX: where a point seen at that time lies in the exhale anatomy (world mm).
    """

    radius_mm: float | None = None
    phantom: Any = None
    sdf: Any = None
    max_diameter_mm: float | None = None
    motion_w: Any = None
    W_T_I: Any = None
    breathing_map: Any = None


@dataclasses.dataclass
class Cohort:
    """Several sweeps padded to one shape, for vmapped fits.

    Attributes:
      sweeps: the original sweeps, in volunteer order.
      frames: ``[V, Nmax, H, W]`` float32, zero-padded.
      labels: ``[V, Nmax, H, W]`` int32, zero-padded.
      W_T_I: ``[V, Nmax, 4, 4]`` float64; padded frames get identity.
      frame_mask: ``[V, Nmax]`` bool, True for real frames.
      volunteer_ids: ``[V]`` int, used to derive per-volunteer keys.
    """

    sweeps: list[Sweep]
    frames: np.ndarray
    labels: np.ndarray
    W_T_I: np.ndarray
    frame_mask: np.ndarray
    volunteer_ids: np.ndarray

    @property
    def size(self) -> int:
        return len(self.sweeps)


@dataclasses.dataclass
class Mesh:
    """A triangle mesh in world mm.

    Attributes:
      vertices: ``[V, 3]`` float64, mm.
      faces: ``[F, 3]`` int64 vertex indices, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    faces: np.ndarray

    def to_trimesh(self):
        import trimesh

        return trimesh.Trimesh(vertices=self.vertices, faces=self.faces, process=False)

    @classmethod
    def from_trimesh(cls, tm) -> "Mesh":
        return cls(vertices=np.asarray(tm.vertices, np.float64), faces=np.asarray(tm.faces, np.int64))
