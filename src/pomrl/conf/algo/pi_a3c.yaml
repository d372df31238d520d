# PI-A3C (Kartal et al. 2019): A3C whose workers 0..k-1 act with the MCTS demonstrator and add the planner-imitation
# loss; with k=0 it is exactly plain A3C. Paper values where the paper gives one; "paper: -" = not stated there.
name: pi_a3c              # a3c (requires k=0) | pi_a3c
gamma: 0.999              # discount; paper: 0.999
t_max: 10                 # steps per game per update = n of the n-step return; paper: - (A3C's usual 5 or 20)
value_coeff: 0.5          # lambda_v, weight of the critic's l2 loss; paper: 0.5
policy_coeff: 1.0         # lambda_pi, weight of the policy-gradient term; paper: 1.0
entropy_coeff: 0.01       # lambda_H, weight of the entropy bonus; paper: 0.01
imitation_coeff: 1.0      # lambda_PI, weight of -log pi(a_MCTS|s) on demonstrator workers; paper: 1
critic_loss: l2           # l2 | l1 | smooth_l1; paper: l2 (squared advantage)
a3c_loss_on_demo: true    # demonstrator trajectories also feed the A3C terms (off-policy: MCTS chose); paper: true
demo_share: 0.0           # 0 = off; else the demonstrators' loss is scaled so their pushes weigh this share of all pushes
                          # (w = s(1-f)/(f(1-s)), f = their share of updates, w <= 1); 1/24 = the paper's 1 of 24 workers
imitation_target: action  # action (paper: -log pi(a_MCTS|s)) | visits (root visit distribution) | values (softmax(Q))
imitation_temperature: 1.0  # T of the soft targets: visits^(1/T), softmax(Q/T); 0 = argmax; unused by action
demo_replay: 0            # 0 = off (paper) | N: every worker replays the demonstrators' last N (obs, planner action)
demo_replay_batch: 64     # pairs per replay minibatch (uniform, with replacement), one minibatch per worker update
demo_replay_coeff: 1.0    # weight of the replay imitation term (same target as imitation_target)
demo_replay_anneal_frames: 0  # 0 = constant weight; else it decays linearly to 0 over this many global frames
safety_coeff: 0.0         # 0 = off (paper); else the weight of -log sum_{a safe} pi(a|s) on every worker: the safe-action
                          # filter as a teacher, so the policy learns to act without it (eval_action_filter: none)
safety_margin: 0.0        # 0 = that term is -log safe mass; > 0 = it is the hinge sum_unsafe relu(z_a - lse_safe(z) + margin)
safety_detach_safe: false # true = the hinge only lowers unsafe logits (safe log-sum-exp detached): it cannot sharpen the policy
safety_start_frames: 0    # global frames before that term starts (0 = from the start): the filtered policy learns to bomb first
student_coeff: 0.0        # 0 = off; else (model.student_head=true) the weight of the student head's term: cross-entropy to the acting
                          # (filtered) policy + the hinge on the filter's unsafe actions, so the student acts without the filter
student_margin: 10.0      # that hinge's margin: each unsafe student logit pushed this far below the safe ones' log-sum-exp
safety_net_coeff: 0.0     # 0 = off; else the weight of the model.safety_net's BCE on the env's safe_mask (its own parameters)
safety_net_unsafe_weight: 5.0  # weight of an unsafe (state, action) pair in that BCE (unsafe actions are the rare class)
filter_leak: 0.0          # 0 = off; else (with model.action_filter=safe) the share of model-free steps on which the
                          # filter is open at the end of its ramp: the policy then meets the cost of unsafe actions
filter_leak_start: 0      # global frames before the filter starts to open
filter_leak_frames: 0     # frames of the linear ramp from 0 to filter_leak (0 = a step at filter_leak_start)
critic_warmup_frames: 0   # 0 = off (paper); else for this many global frames only the value head learns (critic loss
                          # alone; the policy is unchanged): a fine-tuned student's untrained critic catches up first
lr: 1.0e-4                # Adam learning rate; paper: 1e-4
adam_eps: 1.0e-5          # Adam epsilon; paper: 1e-5
weight_decay: 1.0e-5      # Adam (L2) weight decay; paper: 1e-5
max_grad_norm: 40.0       # clip each worker's gradient norm before the push; null = no clipping; paper: -
lock_updates: false       # false = Hogwild (lock-free pushes, as A3C); true = serialise optimiser steps
collect: collector        # data collection: collector (a torchrl Collector per worker) | loop (env.step_and_maybe_reset); same actions and gradients
reuse_acting_graph: true  # true | false: model-free workers run the acting trunk pass with grad and the loss reuses
                          # its graph (no second trunk pass on the window; demonstrator workers ignore it)
