"""CLI: reconstruct a volume from a PLUS sequence as PLUS's ``VolumeReconstructor`` does.

    python -m inrjax.compound --sequence SEQ.igs.mha --config PLUS_CONFIG.xml --out VOLUME.mha

Reads ``ImageToProbe`` and the ``VolumeReconstruction`` element from the config, builds
``ImageToReference`` per frame, compounds with :func:`inrjax.baselines.compounding.paste.compound`
and writes an MHA / NIfTI (by extension, SimpleITK) with PLUS's origin, spacing and extent,
atomically. Grey levels stay uint8, 0 = never hit.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from inrjax.baselines.compounding import CompoundedVolume, CompoundingOptions, compound
from inrjax.data import plus
from inrjax.io.atomic import atomic_path
from inrjax.types import SweepError


def reconstruct(
    sequence: str | os.PathLike,
    config: str | os.PathLike,
    *,
    image_frame: str | None = None,
    reference_frame: str | None = None,
    extent_rule: str = "legacy",
) -> CompoundedVolume:
    """Reconstruct ``sequence`` with the settings of the PLUS ``config`` XML.

    ``image_frame``/``reference_frame`` default to the config's ``ImageCoordinateFrame``/
    ``ReferenceCoordinateFrame`` attributes, else ``Image``/``Reference`` (PLUS's
    ``--image-to-reference-transform=ImageToReference``).

    Raises:
      SweepError: unreadable files, no transform chain, or (:class:`plus.NoValidFramesError`)
        no frame with a valid ImageToReference and ``ImageStatus`` OK.
    """
    cfg = plus.read_plus_config(config)
    seq = plus.read_sequence(sequence)
    attrs = cfg.volume_reconstruction
    if not attrs:
        raise SweepError(f"{cfg.path}: no VolumeReconstruction element")
    img = image_frame or attrs.get("ImageCoordinateFrame", "Image")
    ref = reference_frame or attrs.get("ReferenceCoordinateFrame", "Reference")
    W_T_I, ok = plus.transform_chain(seq, img, ref, cfg)
    valid = ok & seq.image_ok
    plus.require_valid_frames(seq, valid, img, ref, cfg, timestamps=False)
    opts = CompoundingOptions.from_plus(attrs, cfg.hole_filling)
    opts = dataclasses.replace(opts, extent_rule=extent_rule)
    return compound(seq.frames, W_T_I, valid, opts)


def write_volume(result: CompoundedVolume, path: str | os.PathLike, *, compress: bool = False) -> Path:
    """Write ``result.volume`` (``[nz, ny, nx]``) to MHA/NRRD/NIfTI with its grid, atomically."""
    import SimpleITK as sitk

    path = Path(path)
    img = sitk.GetImageFromArray(np.ascontiguousarray(result.volume))
    img.SetOrigin(tuple(float(v) for v in result.grid.origin_mm))
    img.SetSpacing(tuple(float(v) for v in result.grid.spacing_mm))
    with atomic_path(path) as tmp:
        sitk.WriteImage(img, str(tmp), compress)
    return path


def output_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be written, or None: it is a directory, its nearest existing
    ancestor is not a directory, or that folder is not writable (missing folders below it
    are created by the writer)."""
    p = Path(path).absolute()
    if p.is_dir():
        return f"{path} is a directory"
    anc = p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        return f"{path}: {anc} is a file, not a directory"
    if not os.access(anc, os.W_OK | os.X_OK):
        return f"{path}: folder {anc} is not writable"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m inrjax.compound", description=__doc__.splitlines()[0])
    ap.add_argument("--sequence", required=True, help="PLUS sequence file (.igs.mha, .seq.mha, .seq.nrrd)")
    ap.add_argument("--config", required=True, help="PLUS device-set config XML with VolumeReconstruction")
    ap.add_argument("--out", required=True, help="output volume (.mha, .mhd, .nrrd, .nii, .nii.gz)")
    ap.add_argument("--image-frame", default=None, help="image coordinate frame (default: config or Image)")
    ap.add_argument("--reference-frame", default=None, help="reference frame (default: config or Reference)")
    ap.add_argument(
        "--extent-rule", choices=("legacy", "current"), default="legacy",
        help="automatic grid sizing: 'legacy' = the PLUS build of the reference volumes, "
        "'current' = IGSIO source (origin on the spacing lattice, ceil)",
    )
    ap.add_argument("--compress", action="store_true", help="compress the output volume")
    ap.add_argument("--accumulation", default=None, help="also write the accumulation buffer here")
    args = ap.parse_args(argv)
    for flag, path in (("--out", args.out), ("--accumulation", args.accumulation)):
        problem = output_problem(path) if path else None
        if problem:  # checked before the (slow) reconstruction
            print(f"error: {flag} {problem}", file=sys.stderr)
            return 2
    try:
        res = reconstruct(
            args.sequence, args.config, image_frame=args.image_frame,
            reference_frame=args.reference_frame, extent_rule=args.extent_rule,
        )
    except (SweepError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    outputs = [(args.out, res, args.compress)]
    if args.accumulation:
        outputs.append((args.accumulation, CompoundedVolume(res.accumulation, res.accumulation, res.grid), False))
    for path, vol, compress in outputs:
        try:
            write_volume(vol, path, compress=compress)
        except (OSError, RuntimeError) as e:  # RuntimeError: SimpleITK (e.g. unknown extension)
            reason = e.strerror if isinstance(e, OSError) and e.strerror else None
            reason = reason or (str(e).strip().splitlines() or [repr(e)])[-1]
            print(f"error: cannot write {path}: {reason}", file=sys.stderr)
            return 2
    nx, ny, nz = res.grid.shape
    print(f"wrote {args.out}: {nx}x{ny}x{nz} voxels, spacing {res.grid.spacing_mm} mm, origin {res.grid.origin_mm} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
