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
