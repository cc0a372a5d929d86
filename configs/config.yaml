# The main job. `make run` (= `python -m inrjax`) runs this default:
# the analytic tube sweep, the `fast` fit, dense sampling, a mesh and metrics.
defaults:
  - base_config
  - data: synthetic
  - inr: fast
  - train: fast
  - sampling: default
  - mesh: cubes
  - breathing: none
  - qc: "on"
  - baseline: compounding
  - metrics: default
  - volunteer: v1
  - sim: default
  - hydra: default
  - optional debug: null
  - optional experiment: null
  - _self_

experiment: default
seed: 0
