# @package _global_
# Paper Figure 4: vs Rule-based (SimpleAgent): PI-A3C vs PI-A3C-NN (rollouts biased by the policy head) with the recipe.
# Budget: 20 minutes per run; make sweep EXP=fig4 ARGS="seed=0" for one seed
# make sweep EXP=fig4        (on a cluster: make sweep EXP=fig4 ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - /sweep_layout       # pomrl/conf/sweep_layout.yaml: multirun/<exp_name>/<time>/cell=<variant>/seed=<seed>
  - override /opp: simple
exp_name: fig4              # the sweep directory is multirun/fig4/<time>
time_limit_s: 1200            # wall time per run, seconds (the paper compares methods at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
hydra:
  sweeper:
    params:
      variant: fast_pi_r75,fast_pi_nn
      seed: 0,1,2
