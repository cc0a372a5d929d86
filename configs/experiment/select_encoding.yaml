# @package _global_
# Choosing the `fast` preset's positional-encoding L on tuning volunteers, not on V1 / V2:
# the random volunteers r1-r3 (their own anatomy and breathing, drawn with seeds 1-3; never
# scored in Table I), free breathing, exhale frames, 3 fit seeds vmapped in each job. The
# preset's L is the one with the lowest mean INR ASSD over r1-r3 (experiments/README.md,
# select_encoding block); ablate_encoding then shows the same grid on V1.
#
#   python -m inrjax -m experiment=select_encoding
#   python -m experiments.tables ablation multirun/select_encoding/<date>/<time> --readme experiments/README.md
#
# Runtime: see experiments/README.md (select_encoding block).
experiment: select_encoding
seeds: 3
hydra:
  sweeper:
    params:
      volunteer: r1,r2,r3
      inr.num_freqs: 0,4,6,10
