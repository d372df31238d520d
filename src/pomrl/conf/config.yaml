# train root config: python -m pomrl.train [opp=static] [k=1] [rollouts=75] [seed=0] [key=value ...]
# (make train opp=static k=3 rollouts=75 seed=1 ARGS="workers=4 total_frames=2e6"). Docs: docs/training.md
defaults:
  - env: mini_pommerman     # pomrl/conf/env: the game (num_envs = games per worker)
  - opp: static             # pomrl/conf/opp: the opponent (static | random | simple | safe_random); `opp=simple`
  - demo: mcts              # pomrl/conf/demo: the demonstrator of workers 0..k-1 (unused when k=0)
  - algo: pi_a3c            # pomrl/conf/algo: loss weights, t_max, optimiser (pi_a3c | a3c)
  - model: paper            # pomrl/conf/model: the network
  - logger: csv             # pomrl/conf/logger: csv | tensorboard
  - _self_
  - variant: null           # pomrl/conf/variant: a named method of the paper's figures (a3c, pi_a3c_r75, ...); after _self_, so it sets k/rollouts
  - override hydra/job_logging: none   # Hydra writes no log: the run writes its own train.log
  - override hydra/hydra_logging: none

# paper aliases (the Makefile's opp= k= rollouts= seed=)
k: 1                      # demonstrator workers (ranks 0..k-1); 0 = plain A3C; paper: 1, 3, 6
rollouts: 75              # MCTS rollouts per demonstrator move (demo.rollouts); paper: 75, 150
seed: 0                   # run seed: worker seeds come from numpy SeedSequence(seed).spawn(workers)

# run shape and budgets. The defaults fit this 2-core machine: 2 workers x 32 games, ~7-10 min per run.
workers: ${pomrl_default_workers:${k}}  # worker processes; default max(2, k + 1) (2 cores here, and at least one
                          # model-free worker: `make train k=3` runs 4); paper: 24 workers, 1 game each
total_frames: 2000000     # stop after this many env frames, all workers and games (0 = no frame limit)
time_limit_s: 0           # stop after this wall time in seconds, resumed time included (0 = no limit)
resume: null              # a run directory: continue it (last.pt; counters go on, metrics.csv is appended); auto (in a
                          # sweep: make sweep RESUME=...): continue this job's own dir, skip it if its budget is spent
init: null                # start from this checkpoint's network weights (a run dir or .pt, e.g. a pomrl.distill student:
                          # models/a3c_distilled_static.pt); fresh optimiser and counters; null = fresh weights
stats_window: 100         # episodes per group (train/, demo/) behind the windowed reward and rates
log_every_s: 10           # seconds between metrics.csv rows (and status lines)
checkpoint_every_s: 120   # seconds between last.pt writes (and one at the end; final.pt at a clean end)
progress: auto            # tqdm bar on stderr: auto (only on a terminal) | true | false (status lines instead)
eval_games: 200           # games of the run's evaluation vs its own opponent, in its env mode (eval.json); 0 = none
eval_every_s: 0           # seconds between evaluations while training (0 = only at the end: finished or Ctrl-C)
eval_seed: 0              # seed of the evaluation games (pomrl.evaluate's convention; training boards never use it)
eval_modes: [greedy, sample]  # policies evaluated: greedy (most likely action) | sample (softmax draws); the first gives the eval: line
eval_action_filter: null  # the filter the evaluated policy acts with: null = the model's own (model.action_filter) | none | safe
eval_head: policy         # the head the evaluations play: policy | student (model.student_head's, which acts without any filter)
eval_select: none         # keep best.pt, the weights of the periodic evaluation with the best mean reward in this mode: none | greedy | sample
eval_select_seed: 1       # seed of the validation boards the periodic evaluations play when eval_select is set (never eval_seed's)
start_method: forkserver  # multiprocessing start method: forkserver (imports once, forks each worker; Unix) | spawn (Windows) | fork
allow_oversubscribe: false  # start even when workers x ~0.5 GB each exceeds this machine's memory (else: refused at once)

env:
  num_envs: 32            # games per worker (overrides pomrl/conf/env's 16): 32 x t_max 10 = 320-frame updates, the
                          # fastest shape measured on 2 cores (docs/training.md); paper: 1 game per worker
  danger_planes: ${model.danger_planes}  # the env emits the danger planes the model reads (28 + K planes)

hydra:
  run:
    # a resumed run continues in its own directory
    dir: ${pomrl_run_dir:${resume},runs/${now:%Y-%m-%d_%H-%M-%S}_${opp.name}_k${k}_r${rollouts}_s${seed}}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  output_subdir: null     # no .hydra/ dir: the run writes config.yaml itself after validation
  job:
    chdir: false
