# 3-on-1 passing game (paper §2-3) with the "100 % random" baseline: the passer and the
# interceptor both pick uniformly random actions. Run: mas train configs/pass3on1_random.yaml
# Override any key on the command line, e.g. --set trials=10 --set game.options.<option>=<value>.

experiment: random        # name; part of the run folder runs/<game>__<experiment>__<seed>__<time>
seed: 0                   # master seed: episode k is reset with a seed drawn from (seed, k)
trials: 100               # number of episodes

game:
  name: pass3on1_v1       # calibrated (docs/calibration.md); v0: --set game.name=pass3on1_v0
  options: {}             # keyword arguments of envs.pass3on1_v0.parallel_env (see its docstring)

algo:
  name: random            # uniformly random actions for every deciding agent

logging:
  tensorboard: true       # TensorBoard events in the run folder
  log_every: 1            # TensorBoard scalars every N trials (metrics.jsonl gets every trial)
  root: runs              # where run folders are made (unless --run-dir)
