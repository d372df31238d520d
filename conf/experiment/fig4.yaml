# @package _global_
# Paper Figure 4: vs Rule-based, PI-A3C (random rollouts) vs PI-A3C-NN (policy-biased rollouts), 3 seeds.
# Budget on this 2-core machine: each run 3 minutes of wall time (2 workers x 16 games), runs one after the other.
# make sweep EXP=fig4        (on a cluster: make sweep EXP=fig4 ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - override /opp: simple
exp_name: fig4              # the sweep directory is multirun/fig4/<time>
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
      variant: pi_a3c_r75,pi_a3c_nn
      seed: 0,1,2
