"""Conventional freehand compounding: PLUS's volume reconstructor, vectorised in numpy.

Reimplements PLUS's ``vtkPlusPasteSliceIntoVolume`` (optimised path) and
``vtkPlusFillHolesInVolume`` so that a reconstruction reproduces PLUS's own output
(regression volumes in ``shared/data/plus``). Everything is hand-written on purpose: no
library reproduces PLUS's rounding, clipping and accumulation rules, and matching its
regression volumes needs exactly those. One concept a module:

- :mod:`.options`: the settings of a PLUS ``VolumeReconstruction`` element;
- :mod:`.output_grid`: the output :class:`~inrjax.grid.Grid`, set or fitted as PLUS fits it;
- :mod:`.image_mask`: which pixels of a frame are pasted (clip rectangle, fan);
- :mod:`.fixed_point`: PLUS's 18.14 fixed point and accumulation units;
- :mod:`.trilinear`, :mod:`.running_mean`: the LINEAR splat and the integer running MEAN;
- :mod:`.paste`: :func:`compound`, pasting the frames;
- :mod:`.hole_filling`: filling the voxels no pixel reached;
- :mod:`.sweep`: label masks and :class:`~inrjax.types.Sweep` frames;
- :mod:`.paste_jax`, :mod:`.splat_jax`: the float path on the JAX device (import them
  directly; this package does not import JAX).

Volumes are ``[nz, ny, nx]`` (:attr:`inrjax.grid.Grid.zyx_shape`).
"""

from inrjax.baselines.compounding.hole_filling import HoleFillingElement, fill_holes
from inrjax.baselines.compounding.image_mask import pixel_mask
from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.baselines.compounding.output_grid import auto_grid
from inrjax.baselines.compounding.paste import CompoundedVolume, compound
from inrjax.baselines.compounding.sweep import compound_labels, compound_sweep

__all__ = [
    "CompoundedVolume", "CompoundingOptions", "HoleFillingElement", "auto_grid", "compound", "compound_labels",
    "compound_sweep", "fill_holes", "pixel_mask",
]
