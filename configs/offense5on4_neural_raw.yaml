# 5-on-4 offence game (paper §4) with the neural gate on the passer's raw observation: the 36 floats
# of its cameras and own state (envs/offense5on4.py documents them), no abstraction, no state values:
# the kind of learner the paper compares with (Kalyanakrishnan et al. 2006, Half Field Offense: ~23 %
# after ~30,000 trials). It still chooses among the same five behaviours (macro actions), as theirs
# did. Everything else as configs/offense5on4_neural.yaml (the same DQN, replay and circulation).
# Run: mas train configs/offense5on4_neural_raw.yaml    Compare: mas reproduce neural --out DIR
experiment: neural_gate_raw
seed: 0
trials: 50000           # 10x the tabular gate's 5000 (mas reproduce neural sets it so from the tabular budget)

game:
  name: offense5on4_v1  # calibrated (docs/calibration.md); v0: --set game.name=offense5on4_v0
  options: {}

algo:
  name: neural_gate
  input: obs              # the passer's raw observation (36 floats), not the 9 state values
  hidden: [64, 64]        # MLP hidden widths (ReLU), as on the values
  estimators: true        # (the values are computed for the play loop's Features, but not the network's input)
  epsilon: 0.2            # 80 % greedy / 20 % random
  gamma: 0.99             # discount per simulated second: a decision of tau s is discounted by gamma ** tau
  lr: 0.001               # Adam step size
  loss: l2                # squared error: Q regresses on the mean return (Huber's would sit near the median)
  double_dqn: true        # the online network picks the next action, the target network values it
  target: soft            # SoftUpdate after every update; 'hard': a copy every target_interval updates
  target_eps: 0.995       # target <- 0.995 target + 0.005 online per update
  target_interval: 500    # (hard only) updates between copies
  update_every: decision  # one optimizer step per stored decision (after the episode); 'episode': per episode
  updates_per_step: 1     # DQN updates per decision (or per episode)
  replay:
    capacity: 100000      # transitions (~3.5 a trial: the last ~28,000 trials)
    batch_size: 64        # transitions per update
    warmup: 500           # transitions before the first update
    prioritized: false    # torchrl's PrioritizedSampler instead of uniform (needs torchrl's C++ extension)
    alpha: 0.6            # (prioritized) priority exponent
    beta: 0.4             # (prioritized) importance-weight exponent
  device: cpu             # where the master learns: cpu | cuda | auto (cuda where present); players act on cpu
  thresholds:             # not the network's input: the tabular bits, kept in Features for other learners
    pass_value: 0.7
    shot_value: 0.2
    receive_value: 0.1
  pretrain:               # the behaviour modules below the gate: the same as configs/offense5on4.yaml's
    trials: 3000
    seed: 1000000
    gamma: 0.95
    cache: runs/cache
  image_every: 1000       # TensorBoard train/episode: a top view of one episode every 1000 trials
  window: 100             # trials of the train/*_rate scalars

logging:
  tensorboard: true
  log_every: 10           # TensorBoard scalars every 10 trials (metrics.jsonl has every trial)
  root: runs
