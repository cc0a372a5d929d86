# @package _global_
# Correcting what the realistic world breaks (issue 35): per-frame SE(3) pose refinement
# (inr.pose_refine, inrjax/inr/pose_refine.py) and a non-rigid breathing model
# (breathing=motion_nonrigid, inrjax/inr/deformation.py) against exhale gating and the translation
# motion model, with the non-rigid oracle (breathing=motion_nonrigid_oracle: the simulator's true
# breathing map) as the upper bound; realistic world, V1, V2 and five held-out random volunteers
# (h1-h5, seeds 101-105), 3 fit seeds per job. Every mesh by marching cubes (the targets are accuracy,
# not roughness, and the GPU machine has no pymeshlab for the paper chain). Two multiruns into one
# folder (the second adds the pose refinement to gating and to the non-rigid model):
#
#   python -m inrjax -m experiment=correct_world hydra.sweep.dir=multirun/correct_world/<stamp>/modes
#   python -m inrjax -m experiment=correct_world breathing=exhale,motion_nonrigid inr.pose_refine.enabled=true \
#       hydra.sweep.dir=multirun/correct_world/<stamp>/pose
#   python -m experiments.tables correct_world multirun/correct_world/<stamp>
#
# Runtime (2 CPU cores, 2026-12-24): 37 jobs (the oracle on V1, V2 only) 73 min of job time, about
#   2 min a job plus 1.5 min per volunteer's sweep. Measured (results/experiments/correct_world.md):
#   pose refinement leaves every pose error as it was (0.67-3.10 mm, almost all of it one offset of
#   the whole sweep, which the images cannot see); the non-rigid model beats gating on ASSD and
#   |diameter error| on 1 of 5 held-out volunteers (target 4), the translation model on 1 of 5; the
#   true breathing map is 0.01-0.03 mm ASSD better than the translation model on V1 and V2.
defaults:
  - override /mesh: cubes
  - override /scan: free
experiment: correct_world
seeds: 3
baseline:
  mesh_method: cubes
hydra:
  sweeper:
    params:
      volunteer: v1,v2,h1,h2,h3,h4,h5
      breathing: exhale,motion,motion_nonrigid,motion_nonrigid_oracle
