"""One entry point for every kind of volunteer config: parametric presets and CT label maps.

``build(d, measure)`` takes the plain keys of a ``configs/volunteer/*.yaml`` file and returns
what a simulation and its scoring need: the anatomy pytree (:class:`sim.anatomy.phantom.Volunteer`
or :class:`sim.anatomy.labelmap.LabelMapVolunteer`; both implement
:class:`sim.anatomy.base.Anatomy`), its breathing, name, seed, the aorta's signed distance on
the host and its maximum diameter.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import numpy as np

from sim import breathing as br
from sim.anatomy import presets
from sim.anatomy.base import Anatomy, aorta_sdf_host

KINDS = ("parametric", "labelmap")


@dataclasses.dataclass(frozen=True)
class VolunteerSetup:
    """A built volunteer.

    Attributes:
      name, seed: from the config (the seed also derives the sweep's noise keys).
      vol: the rest anatomy pytree; breath: its breathing (:mod:`sim.breathing`).
      max_diameter_mm: maximum outer-wall aorta diameter, mm.
    """

    name: str
    seed: int
    vol: Anatomy
    breath: br.BreathingParams
    max_diameter_mm: float

    def sdf(self, points_mm, chunk: int = 65536) -> np.ndarray:
        """Signed distance (mm, < 0 inside) to the rest aorta wall at patient-frame points
        ``[..., 3]`` mm, evaluated on the host in fixed-size compiled chunks."""
        pts = np.asarray(points_mm, np.float64)
        flat = pts.reshape(-1, 3)
        return aorta_sdf_host(self.vol, flat, chunk).reshape(pts.shape[:-1])


def build(d: dict[str, Any] | None, measure=None) -> VolunteerSetup:
    """A volunteer from the plain keys of ``configs/volunteer/*.yaml`` (``None``: v1).

    ``kind`` picks the type: ``parametric`` (default; name, seed, anatomy, breathing: see
    :class:`sim.anatomy.presets.Preset`) or ``labelmap`` (name, seed, path, labels, breathing
    and the knobs of :class:`sim.anatomy.labelmap_load.LabelMapConfig`). Both draw the
    anatomy's randomness from ``fold_in(PRNGKey(seed), 0)`` and the breathing from
    ``fold_in(.., 1)``. A label map needs ``measure``, the aorta's centreline and diameters
    from its mesh (:data:`sim.anatomy.labelmap_load.AortaMeasure`, e.g.
    :func:`inrjax.metrics.diameter.max_diameter`); a parametric volunteer ignores it.
    """
    if not d:
        preset = presets.v1()
        vol, breath = preset.build()
        return VolunteerSetup(preset.name, preset.seed, vol, breath, float(vol.true_max_diameter_mm()))
    d = dict(d)
    kind = d.pop("kind", "parametric")
    if kind == "parametric":
        preset = presets.Preset.from_dict(d)
        vol, breath = preset.build()
        return VolunteerSetup(preset.name, preset.seed, vol, breath, float(vol.true_max_diameter_mm()))
    if kind == "labelmap":
        from sim.anatomy import labelmap_load

        name, seed = str(d.get("name", "labelmap")), int(d.get("seed", 0))
        cfg = labelmap_load.LabelMapConfig.from_dict(d)
        if measure is None:
            raise ValueError("a label-map volunteer needs measure= (the aorta's centreline and diameters from its "
                             "mesh, e.g. inrjax.metrics.diameter.max_diameter)")
        root = jax.random.PRNGKey(seed)
        vol = labelmap_load.load_volunteer(cfg, jax.random.fold_in(root, 0), measure)
        breath = br.sample_breathing(jax.random.fold_in(root, 1),
                                     br.BreathingConfig.from_dict(dict(d.get("breathing") or {})))
        return VolunteerSetup(name, seed, vol, breath, float(vol.true_max_diameter_mm()))
    raise ValueError(f"volunteer.kind={kind!r} is not one of {KINDS}")
