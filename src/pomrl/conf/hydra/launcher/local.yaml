# submitit on this machine: each sweep job in its own fresh process (safe with the spawned A3C workers, unlike
# joblib/loky). Size parallel jobs so that jobs x workers <= cores: on 2 cores keep the basic (sequential) launcher.
defaults:
  - submitit_local
timeout_min: 720          # per job wall time limit (minutes)
cpus_per_task: ${workers} # one core per A3C worker process
gpus_per_node: 0          # CPU only
nodes: 1                  # one machine
tasks_per_node: 1         # one training process per job
