# @package _global_
# Paper Figure 3a: vs Static, A3C vs PI-A3C with one demonstrator at 75 and 150 rollouts, 3 seeds.
# Budget on this 2-core machine: each run 3 minutes of wall time (2 workers x 16 games), runs one after the other.
# make sweep EXP=fig3a        (on a cluster: make sweep EXP=fig3a ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - override /opp: static
exp_name: fig3a              # the sweep directory is multirun/fig3a/<time>
time_limit_s: 180             # wall time per run, seconds (the paper compares methods at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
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
      variant: a3c,pi_a3c_r75,pi_a3c_r150
      seed: 0,1,2
