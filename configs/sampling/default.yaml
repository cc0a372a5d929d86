spacing_mm: 1.0
chunk: 65536
supersample: 1   # >1: average the field over s^3 points per voxel (partial volume), not its centre
write_nifti: true
write_mha: true
write_npz: true   # fields.npz (label volumes + grid): python -m experiments.rescore re-meshes from it
