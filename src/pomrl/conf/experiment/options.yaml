# @package _global_
# Issue 12: the paper's future-work options, each on PI-A3C (fast_pi_r75, the recipe), beside plain PI-A3C and A3C,
# at equal wall time, vs Static, 3 seeds. Budget on this 2-core machine: 10 minutes per run, one run after the other
# (8 cells x 3 seeds = 4 hours; cut it with resume: make sweep EXP=options RESUME=multirun/options/<time>).
# make sweep EXP=options                     vs SimpleAgent: make sweep EXP=options ARGS="opp=simple"
# one option only:                           make sweep EXP=options ARGS="variant=fast_pi_r75,fast_pi_values"
defaults:
  - /sweep_layout       # pomrl/conf/sweep_layout.yaml: multirun/<exp_name>/<time>/cell=<variant>/seed=<seed>
  - override /opp: static
exp_name: options            # the sweep directory is multirun/options/<time>
time_limit_s: 600             # wall time per run, seconds (every option is compared at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
hydra:
  sweeper:
    params:
      variant: fast_a3c,fast_pi_r75,fast_pi_visits,fast_pi_values,fast_pi_danger,fast_pi_adaptive,fast_pi_replay,fast_pi_learned_opp
      seed: 0,1,2
