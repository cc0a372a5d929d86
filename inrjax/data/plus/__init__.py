"""PLUS toolkit sequence files (``.igs.mha`` / ``.seq.mha`` / ``.seq.nrrd``) and config XML.

A PLUS sequence is one image stack ``[N, H, W]`` (uint8 here) plus per-frame text fields
(:mod:`.sequence`, read from MetaImage :mod:`.metaimage` or NRRD :mod:`.nrrd` files). The
calibration ``ImageToProbe`` usually lives in the device-set config XML
(``CoordinateDefinitions``), with the ``VolumeReconstruction`` settings (:mod:`.config`).

Conventions (PLUS): pixel ``(x, y)`` = (column, row) of the image in ``MF`` orientation
(x towards the transducer's marked side, y away from the transducer); pixel centres sit
at integer coordinates and the image spacing is 1, so ``ImageToProbe`` carries the mm scale.
``ImageToReference = inv(ReferenceToTracker) @ ProbeToTracker @ ImageToProbe`` is found by
walking the graph of available transforms (:mod:`.transforms`, like PLUS's transform
repository). :mod:`.sweep` maps a sequence to a :class:`~inrjax.types.Sweep`; :mod:`.writer`
writes one back as a sequence PLUS reads.
"""

from inrjax.data.plus.config import PlusConfig, read_plus_config
from inrjax.data.plus.sequence import PlusSequence, read_sequence, to_mf
from inrjax.data.plus.sweep import INTENSITY_SCALE, frames_to_uint8, linear_geometry, read_plus_sweep, sweep_from_sequence
from inrjax.data.plus.transforms import NoValidFramesError, require_valid_frames, transform_chain
from inrjax.data.plus.writer import write_sequence

__all__ = [
    "INTENSITY_SCALE", "NoValidFramesError", "PlusConfig", "PlusSequence", "frames_to_uint8", "linear_geometry",
    "read_plus_config", "read_plus_sweep", "read_sequence", "require_valid_frames", "sweep_from_sequence",
    "to_mf", "transform_chain", "write_sequence",
]
