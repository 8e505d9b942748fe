# Fig. 7, "multi-module, with schedule": the passer learns with primitive (xd, yd, wd) actions against
# the scripted interceptor: right side for 250 trials, left for 250, then a random side every trial.
experiment: multi_schedule
seed: 0
trials: 750
game:
  name: pass3on1
  options:
    passer_actions: primitive   # 27 actions: (xd, yd, wd) in {-v, 0, v} x {-v, 0, v} x {-w, 0, w}
    interceptor: schedule       # right 250 trials, left 250, then random
    schedule_stage: 250
algo:
  name: modular
  learners:
    passer_0:
      max_modules: 4            # modules are assigned automatically, up to this many
      window: 10
      spawn_threshold: 0.1
      patience: 10
      min_experience: 200
      gamma: 0.5                # per simulated second
      q_init: 0.0
      epsilon: 0.1
      # §2.4: the ball's centroid on the normal image, the angle between the ball and the
      # interceptor, the angles between the ball and the receivers (omni camera).
      state:
        - {obs: ball_u, edges: [-0.5, -0.15, 0.15, 0.5], hidden_when: ball_visible}
        - {obs: ball_v, edges: [-0.4, 0.2]}
        - {angle: [ball_bearing, interceptor_bearing], edges: [-0.6, -0.2, 0.2, 0.6]}
        - {angle: [ball_bearing, left_bearing], edges: [-0.15, 0.15, 0.5]}
        - {angle: [ball_bearing, right_bearing], edges: [-0.5, -0.15, 0.15]}
logging:
  tensorboard: true
