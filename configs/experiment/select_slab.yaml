# @package _global_
# Choosing the `fast` preset's slab thickness (train.slab_mm) on tuning volunteers, not on
# V1 / V2: the random volunteers r1-r3 (drawn with seeds 1-3; never scored in Table I), free
# breathing, exhale frames, the emulated segmenter, 3 fit seeds vmapped in each job. The preset's
# slab is the one with the lowest mean INR ASSD over r1-r3 (results/experiments/select_slab.md, select_slab
# block); ablate_slab shows the same knob on V1 / V2 with perfect masks.
#
#   python -m inrjax -m experiment=select_slab
#   python -m experiments.tables selection multirun/select_slab/<date>/<time> --key train.slab_mm
#
# Runtime (2 shared CPU cores, seeds 3, 2026-12-15): 16.4 min for the 12 jobs, r1-r3 simulated
#   in them. Result (that run): slab 2 mm (mean INR ASSD over r1-r3 0.44 mm; planes 0.59, 1 mm
#   0.49, 4 mm 0.46; compounding 0.51), so configs/train/fast.yaml has slab_mm: 2.0.
experiment: select_slab
seeds: 3
hydra:
  sweeper:
    params:
      volunteer: r1,r2,r3
      train.slab_mm: 0,1,2,4
