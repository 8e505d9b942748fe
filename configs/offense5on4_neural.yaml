# 5-on-4 offence game (paper §4) with the neural gate: a torchrl DQN (MLP Q-network, double DQN, target
# network, replay) over the gate's 9 state values before binarization (4 pass values, 1 dribble-shoot
# value, 4 estimated receiver values): the same information as the tabular gate, not binarized. The
# behaviour modules below it are the tabular gate's (pretrained first, cached). 80 % greedy while
# learning; after each episode the team's network, learned from all its passers' transitions (a shared
# replay), is every attacker's. Players act on the master's network they are given; the master learns.
# Run: mas train configs/offense5on4_neural.yaml    Compare: mas reproduce neural --out DIR
experiment: neural_gate
seed: 0
trials: 5000            # the tabular gate's budget (configs/offense5on4.yaml), so the two compare at the same trials

game:
  name: offense5on4_v1  # calibrated (docs/calibration.md); v0: --set game.name=offense5on4_v0
  options: {}

algo:
  name: neural_gate
  input: values           # the 9 state values; 'obs': the passer's raw observation (offense5on4_neural_raw.yaml)
  hidden: [64, 64]        # MLP hidden widths (ReLU)
  estimators: true        # the receivers' estimators among the values (9 inputs; false: 5)
  epsilon: 0.2            # 80 % greedy / 20 % random, as the tabular gate
  gamma: 0.99             # discount per simulated second: a decision of tau s is discounted by gamma ** tau
  lr: 0.001               # Adam step size
  loss: l2                # DQNLoss distance: squared error, whose minimum is the mean return; Huber's (smooth_l1)
                          # is near the median, and with ~10 % goals the median return knows no goal
  double_dqn: true        # the online network picks the next action, the target network values it
  target: soft            # SoftUpdate after every update; 'hard': a copy every target_interval updates
  target_eps: 0.995       # target <- 0.995 target + 0.005 online per update
  target_interval: 500    # (hard only) updates between copies
  update_every: decision  # one optimizer step per stored decision (after the episode); 'episode': per episode
  updates_per_step: 1     # DQN updates per decision (or per episode)
  replay:
    capacity: 100000      # transitions (~3.5 a trial: every trial of a 5000-trial run is kept)
    batch_size: 64        # transitions per update
    warmup: 500           # transitions before the first update (~80 trials of random-ish play)
    prioritized: false    # torchrl's PrioritizedSampler instead of uniform (needs torchrl's C++ extension)
    alpha: 0.6            # (prioritized) priority exponent
    beta: 0.4             # (prioritized) importance-weight exponent
  device: cpu             # where the master learns: cpu | cuda | auto (cuda where present); players act on cpu
  thresholds:             # not the network's input: the tabular bits, kept in Features for other learners
    pass_value: 0.7
    shot_value: 0.2
    receive_value: 0.1
  pretrain:               # the behaviour modules: the same as configs/offense5on4.yaml's (the same cache file)
    trials: 3000          # random-behaviour episodes for the modules
    seed: 1000000
    gamma: 0.95
    cache: runs/cache
  image_every: 100        # TensorBoard train/episode: a top view of one episode every 100 trials
  window: 100             # trials of the train/*_rate scalars

logging:
  tensorboard: true
  log_every: 1
  root: runs
