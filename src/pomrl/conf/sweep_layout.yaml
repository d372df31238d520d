# @package _global_
# The directory layout every sweep preset (pomrl/conf/experiment/*.yaml) shares, one copy: each preset lists it
# first in its defaults and sets exp_name and hydra.sweeper.params. pomrl.plot and resume=auto read this layout.
hydra:
  mode: MULTIRUN           # a preset is always a sweep
  sweep:
    dir: multirun/${exp_name}/${now:%Y-%m-%d_%H-%M-%S}       # one directory per sweep
    subdir: cell=${hydra.job.override_dirname}/seed=${seed}   # one folder per cell, then per seed
  job:
    config:
      override_dirname:
        # keys that do not name a cell (the seed, the budget, the plumbing) stay out of its folder name
        exclude_keys: [seed, experiment, exp_name, time_limit_s, total_frames, workers, resume, hydra/launcher]
