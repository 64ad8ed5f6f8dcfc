# SLURM sweeps: python -m tsloco.train -m hydra/launcher=slurm 'seed=range(5)' action=task,joint
defaults:
  - submitit_slurm
timeout_min: 1440
cpus_per_task: 16
tasks_per_node: 1
mem_gb: 16
nodes: 1
partition: null
