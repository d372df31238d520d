# Mini-Pommerman env (OneVsOne-v0 rules, 8x8, 2 players)
num_envs: 16            # games held by one env instance (batch size B); one worker holds one env
start_mode: random_corners  # reference: agent 0 at (1,1), agent 1 at (6,6) | random_corners (paper: random corner each episode)
tie_mode: paper         # reference: double death before step 800 gives 0,0 | paper: every tie gives -1,-1
learner_seat: random    # random (drawn per episode, paper/training default) | 0 | 1
danger_planes: 0        # 0 (paper: 28 planes) | K <= 15: K more planes, pomrl.features.danger's (train: = model.danger_planes)
max_steps: 800          # episode limit of the reference game (rules.md §5); informational, fixed by the rules
