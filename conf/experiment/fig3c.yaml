# @package _global_
# Paper Figure 3c: vs Rule-based, PI-A3C with 1, 3 and 6 demonstrators at 150 rollouts (8 workers), 3 seeds.
# Budget on this 2-core machine: each run 3 minutes of wall time (8 workers x 4 games), runs one after the other.
# make sweep EXP=fig3c        (on a cluster: make sweep EXP=fig3c ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - override /opp: simple
exp_name: fig3c              # the sweep directory is multirun/fig3c/<time>
time_limit_s: 180             # wall time per run, seconds (the paper compares methods at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
workers: 8                # k = 6 needs more workers than demonstrators (paper: 24 workers)
env:
  num_envs: 4             # games per worker (8 workers x 4 games)
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/${exp_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: cell=${hydra.job.override_dirname}/seed=${seed}   # one folder per cell, then per seed
  job:
    config:
      override_dirname:
        exclude_keys: [seed, experiment, exp_name, time_limit_s, total_frames, workers, hydra/launcher]
  sweeper:
    params:
      variant: pi_a3c_k1,pi_a3c_k3,pi_a3c_k6
      seed: 0,1,2
