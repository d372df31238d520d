# Slurm through submitit: `make sweep EXP=fig3a ARGS="hydra/launcher=slurm hydra.launcher.partition=cpu"`
defaults:
  - submitit_slurm
timeout_min: 720          # per job wall time limit (minutes)
cpus_per_task: ${workers} # one core per A3C worker process
mem_gb: 16                # memory per job
nodes: 1                  # A3C is shared-memory: one node per job
tasks_per_node: 1         # one training process per job (it spawns its workers)
partition: null           # your cluster's partition
array_parallelism: 64     # jobs of the sweep running at once
