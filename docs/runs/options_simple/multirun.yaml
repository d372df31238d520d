hydra:
  run:
    dir: ${pomrl_run_dir:${resume},runs/${now:%Y-%m-%d_%H-%M-%S}_${opp.name}_k${k}_r${rollouts}_s${seed}}
  sweep:
    dir: multirun/options/2026-12-18_17-20-00
    subdir: cell=${hydra.job.override_dirname}/seed=${seed}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      variant: fast_a3c,fast_pi_r75,fast_pi_visits,fast_pi_values,fast_pi_danger,fast_pi_adaptive,fast_pi_replay,fast_pi_learned_opp
      seed: 0,1,2
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  job_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: null
  overrides:
    hydra:
    - hydra.sweep.dir=multirun/options/2026-12-18_17-20-00
    task:
    - +experiment=options
    - resume=auto
    - opp=simple
    - variant=fast_pi_r75
    - seed=0
  job:
    name: train
    chdir: false
    override_dirname: opp=simple,variant=fast_pi_r75
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - seed
        - experiment
        - exp_name
        - time_limit_s
        - total_frames
        - workers
        - resume
        - hydra/launcher
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/src/pomrl/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      experiment: options
      variant: fast_pi_r75
      logger: csv
      model: paper
      algo: pi_a3c
      demo: mcts
      opp: simple
      env: mini_pommerman
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: none
      hydra/hydra_logging: none
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
env:
  num_envs: 32
  start_mode: random_corners
  tie_mode: paper
  learner_seat: random
  danger_planes: ${model.danger_planes}
  max_steps: 800
opp:
  name: simple
demo:
  name: mcts
  rollouts: ${rollouts}
  depth: 25
  c: 1.4142135623730951
  rollout_policy: random
  opponent_model: ${opp.name}
  trigger: always
  budget: fixed
  adaptive_ratio: 4.0
  action_filter: safe
  opp_model_lr: 0.01
  opp_model_steps: 4
algo:
  name: pi_a3c
  gamma: 0.999
  t_max: 10
  value_coeff: 0.5
  policy_coeff: 1.0
  entropy_coeff: 0.01
  imitation_coeff: 1.0
  critic_loss: l2
  a3c_loss_on_demo: true
  demo_share: 0.0
  imitation_target: action
  imitation_temperature: 1.0
  demo_replay: 0
  demo_replay_batch: 64
  demo_replay_coeff: 1.0
  demo_replay_anneal_frames: 0
  safety_coeff: 0.0
  safety_net_coeff: 0.0
  safety_net_unsafe_weight: 5.0
  filter_leak: 0.0
  filter_leak_start: 0
  filter_leak_frames: 0
  critic_warmup_frames: 0
  lr: 0.0005
  adam_eps: 1.0e-05
  weight_decay: 1.0e-05
  max_grad_norm: 40.0
  lock_updates: false
  collect: loop
  reuse_acting_graph: true
model:
  name: paper
  channels: 32
  conv_layers: 4
  kernel_size: 3
  hidden: 128
  activation: relu
  masked_actions: false
  action_filter: safe
  safety_net: false
  safety_threshold: 0.5
  danger_planes: 0
  compute_dtype: auto
logger:
  backend: csv
k: 1
rollouts: 75
seed: 0
workers: ${pomrl_default_workers:${k}}
total_frames: 0
time_limit_s: 600
resume: auto
init: null
stats_window: 100
log_every_s: 10
checkpoint_every_s: 120
progress: false
eval_games: 200
eval_every_s: 0
eval_seed: 0
eval_modes:
- sample
- greedy
eval_action_filter: null
start_method: forkserver
allow_oversubscribe: false
exp_name: options
