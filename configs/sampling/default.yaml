spacing_mm: 1.0
chunk: 65536
write_nifti: true
write_mha: true
write_npz: true   # fields.npz (label volumes + grid): python -m experiments.rescore re-meshes from it
