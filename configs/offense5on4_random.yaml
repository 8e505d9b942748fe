# 5-on-4 offence game (paper §4) with the "100 % random" baseline: the passer (the offence
# player nearest the ball) picks one of its 5 macro actions uniformly at random; receivers and
# defence are scripted. The paper reports 2 % success, 97 % failure, 1 % draw for it.
# Run: mas train configs/offense5on4_random.yaml [--set trials=1000]

experiment: random        # name; part of the run folder runs/<game>__<experiment>__<seed>__<time>
seed: 0                   # master seed: episode k is reset with a seed drawn from (seed, k)
trials: 100               # number of episodes

game:
  name: offense5on4_v1    # calibrated (docs/calibration.md); v0: --set game.name=offense5on4_v0
  options: {}             # keyword arguments of envs.offense5on4_v0.parallel_env (see its docstring)

algo:
  name: random            # uniformly random actions for every deciding agent

logging:
  tensorboard: true       # TensorBoard events in the run folder
  log_every: 1            # TensorBoard scalars every N trials (metrics.jsonl gets every trial)
  root: runs              # where run folders are made (unless --run-dir)
