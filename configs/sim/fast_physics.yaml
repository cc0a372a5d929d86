# The robot loop at a 4 ms physics step (25 substeps a frame instead of 50), for cohorts on a
# GPU: `python -m inrjax.app.sim sim=fast_physics ...`, `python -m inrjax sim=fast_physics ...`.
# On an H100 (2026-12-15, docs/bench-history.md, 2026-12-15 (eec15fb)) 8 volunteers' 60 s sweeps take 7.1 s
# (one program, 128 px frames; the 2 ms default: 13.7 s). On the CPU (V1, V2 free breathing,
# 600 frames) the loop meets the robot criteria as the 2 ms one does: force 5 +- 1 N in 99.4 %
# of frames (sd 0.23 / 0.30 N against 0.22 / 0.31), centring 100 %, V2's probe path within
# 0.25 mm (p95) of the 2 ms one; the host loop is 2x faster. It is a different sweep, not the
# same one faster: on Table I's longer sweeps the exhale filter keeps other frames (112 / 119
# free-breathing training frames against 117 / 125) and single-sweep numbers move as much as
# between two draws (`table1_fast_physics` in results/experiments/table1.md). Results made with it
# are new results (the sweep cache keys on it).
defaults:
  - default
  - _self_
timestep_s: 0.004
