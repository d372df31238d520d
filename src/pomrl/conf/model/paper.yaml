# the paper's network (appendix): 4 conv x 32 filters 3x3 stride 1 pad 1, dense 128, softmax policy + linear value
name: paper               # model name (informational)
channels: 32              # filters per conv layer; paper: 32
conv_layers: 4            # conv layers; paper: 4
kernel_size: 3            # conv kernel (odd; padding keeps 8x8); paper: 3
hidden: 128               # dense layer units; paper: 128
activation: relu          # relu | elu | tanh; paper: -
masked_actions: false     # true: MaskedCategorical on the env's action_mask; paper: false (plain softmax)
action_filter: none       # none (paper) | safe: sample only actions safe_random's check does not prove fatal (env safe_mask; needs demo.action_filter=safe when k > 0) | learned: acting only (evaluation), within the safety_net's safe actions
safety_net: false         # true: a small network of its own (2 conv x 16 + dense 128) learns the filter's safe_mask (algo.safety_net_coeff)
safety_threshold: 0.5     # the learned filter allows an action when the safety_net's P(safe) >= this
danger_planes: 0          # 0 (paper: 28 planes) | K <= 15: K more planes, the cells the known bombs/flames make deadly after steps 1..K (pomrl.features.danger); used by pomrl.distill's students and the hinge_*, fast_student, fast_finetune presets
student_head: false       # true: a second policy head (on the hidden layer, or on its own trunk: student_trunk) learns to act WITHOUT the filter (algo.student_coeff); eval_head=student plays it
student_trunk: shared     # the student head's input: shared (the policy's hidden; its term trains that trunk) | separate (a trunk of its own; the teacher learns as without it)
critic: shared            # shared (paper: the value head reads the policy's trunk) | separate: the critic has a trunk of its own (same layers), moved by no other loss
compute_dtype: auto       # trunk arithmetic: auto (bfloat16 where the CPU has native bf16, e.g. AMX) | float32
                          # | bfloat16; weights, gradients, heads and losses stay float32; paper: float32
