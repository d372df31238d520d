# @package _global_
# Paper Figure 3c: vs Rule-based (SimpleAgent): k = 1, 3, 6 demonstrators at 150 rollouts with the recipe, equal resources
# (8 workers x 4 games each). Budget: 20 minutes per run; make sweep EXP=fig3c ARGS="seed=0" for one seed
# make sweep EXP=fig3c        (on a cluster: make sweep EXP=fig3c ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - /sweep_layout       # pomrl/conf/sweep_layout.yaml: multirun/<exp_name>/<time>/cell=<variant>/seed=<seed>
  - override /opp: simple
exp_name: fig3c              # the sweep directory is multirun/fig3c/<time>
time_limit_s: 1200            # wall time per run, seconds (the paper compares methods at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
workers: 8                # k = 6 needs more workers than demonstrators (paper: 24 workers)
env:
  num_envs: 4             # games per worker (8 workers x 4 games)
hydra:
  sweeper:
    params:
      variant: fast_pi_r150,fast_pi_k3,fast_pi_k6
      seed: 0,1,2
