spacing_mm: 1.0
chunk: 65536
write_nifti: true
write_mha: true
