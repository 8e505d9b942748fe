# 5-on-4 offence game (paper §4, Fig. 13): the two-layer gate with the receivers' state value
# estimators: gate state = 4 pass values, 1 dribble-shoot value, 4 estimated receiver values, binarized
# (512 states); 80 % greedy while learning; gate tables circulated among the five attackers after
# every episode. The behaviour modules are pretrained first (cached; `mas pretrain` does it alone).
# Run: mas train configs/offense5on4.yaml      Figures: mas reproduce fig13 --out DIR
experiment: gate
seed: 0
trials: 5000            # at least the 1500 asked: the 512-state gate needs ~5000 to learn what its
                        # state allows (docs/reproduction.md); Fig. 15's gate runs as long, so the two
                        # compare at convergence

game:
  name: offense5on4_v1  # calibrated (docs/calibration.md); v0: --set game.name=offense5on4_v0
  options: {}

algo:
  name: gate
  estimators: true        # false: configs/offense5on4_no_estimators.yaml (Fig. 15)
  epsilon: 0.2            # 80 % greedy / 20 % random
  alpha: 0.001            # gate step size: its floor under the visits schedule
  alpha_schedule: visits  # step max(alpha, 1/n) at an entry's n-th update (a sample average: an entry's
                          # first updates count fully, not by alpha); 'constant': alpha every update
                          # (it learned less, docs/reproduction.md)
  gamma: 0.99             # gate discount per simulated second (semi-Markov: gamma ** (frames * dt))
  q_init: 0.0
  thresholds:             # bit = value >= threshold, chosen from the values' quantiles (docs/reproduction.md)
    pass_value: 0.7       # V_pass: estimated probability that the receiver traps the pass
    shot_value: 0.2       # V_shoot: discounted probability that dribble-shoot scores
    receive_value: 0.1    # V_receive of receiver i's reconstructed view (P(reception) x its V_shoot)
  pretrain:
    trials: 3000          # random-behaviour episodes for the modules
    seed: 1000000
    gamma: 0.95
    cache: runs/cache     # behaviours-<hash of pretrain + game + bins>.mas
  image_every: 100        # TensorBoard train/episode: a top view of one episode every 100 trials
  window: 100

logging:
  tensorboard: true
  log_every: 1
  root: runs
