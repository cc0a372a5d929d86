# @package _global_
# Choosing the `fast` preset's positional-encoding L on tuning volunteers, not on V1 / V2:
# the random volunteers r1-r3 (their own anatomy and breathing, drawn with seeds 1-3; never
# scored in Table I), free breathing, exhale frames, 3 fit seeds vmapped in each job. The
# preset's L is the one with the lowest mean INR ASSD over r1-r3 (results/experiments/select_encoding.md,
# select_encoding block); ablate_encoding then shows the same grid on V1.
#
#   python -m inrjax -m experiment=select_encoding
#   python -m experiments.tables selection multirun/select_encoding/<date>/<time>
#
# Runtime (2 shared CPU cores, fast preset, seeds 3): 15 min of job time for the 12 jobs (22 min
#   wall with r2 and r3 simulated first; 2026-12-15). Result (that run): L = 6 (mean INR ASSD over r1-r3 0.59 mm;
#   L = 10 0.71, L = 4 1.34, L = 0 2.52: with few frequencies the label field collapses over
#   part of the vessel on some volunteers), so configs/inr/fast.yaml keeps L = 6.
experiment: select_encoding
seeds: 3
hydra:
  sweeper:
    params:
      volunteer: r1,r2,r3
      inr.num_freqs: 0,4,6,10
