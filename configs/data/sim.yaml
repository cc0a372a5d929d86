# A sweep simulated by sim/ (robot + volunteer + breathing + B-mode + segmenter), with the
# volunteer's aorta as ground truth. Pick the volunteer with volunteer=v1|v2|random and the
# robot loop with sim=... (configs/sim/).
kind: sim
holdout_every: 0
