# @package _global_
# Paper Figure 3b: vs Rule-based (SimpleAgent): A3C, PI-A3C 75, PI-A3C 150 rollouts, for the paper family (paper_*) and
# the recipe (fast_*), and A3C, PI-A3C 75, PI-A3C 150 and 75's control without search (hinge_pi_safe_random) for the
# hinge family (hinge_*: no filter when acting, docs/results.md), 3 seeds.
# Budget on this 2-core machine: 10 minutes of wall time per run (2 workers x 32 games), one run after the other;
# one family: make sweep EXP=fig3b ARGS="variant=hinge_a3c,hinge_pi_r75,hinge_pi_r150,hinge_pi_safe_random"
# make sweep EXP=fig3b        (on a cluster: make sweep EXP=fig3b ARGS="hydra/launcher=slurm time_limit_s=43200")
defaults:
  - /sweep_layout       # pomrl/conf/sweep_layout.yaml: multirun/<exp_name>/<time>/cell=<variant>/seed=<seed>
  - override /opp: simple
exp_name: fig3b              # the sweep directory is multirun/fig3b/<time>
time_limit_s: 600            # wall time per run, seconds (the paper compares methods at equal wall time)
total_frames: 0           # no frame limit
progress: false           # status lines instead of a bar (sweep logs)
hydra:
  sweeper:
    params:
      variant: paper_a3c,paper_pi_a3c_r75,paper_pi_a3c_r150,fast_a3c,fast_pi_r75,fast_pi_r150,hinge_a3c,hinge_pi_r75,hinge_pi_r150,hinge_pi_safe_random
      seed: 0,1,2
