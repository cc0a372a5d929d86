# SLURM via Hydra's submitit launcher: every multirun job becomes one SLURM job, unchanged.
#   python -m inrjax --multirun hydra/launcher=slurm hydra.launcher.partition=gpu \
#       inr.num_freqs=0,4,6,10 seed=0,1,2
defaults:
  - submitit_slurm

timeout_min: 120
gpus_per_node: 1
tasks_per_node: 1
cpus_per_task: 8
mem_gb: 32
nodes: 1
name: inrjax-${experiment}
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
