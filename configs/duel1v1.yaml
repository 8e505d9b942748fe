# Table 1 (paper §3): passer and interceptor learn simultaneously from scratch with macro actions,
# 1500 trials, no schedule; each assigns up to two learning modules by itself.
#   passer_0:      0 turn left around the ball, 1 turn right around the ball, 2 approach and kick
#   interceptor_0: 0 block the pass way to the left receiver, 1 to the right one
# Then: mas reproduce table1 (or mas eval RUN --restrict passer_0=0 --restrict interceptor_0=0,1 ...).
experiment: duel1v1
seed: 0
trials: 1500
game:
  name: pass3on1
  options:
    passer_actions: macro
    interceptor: learning
algo:
  name: modular
  learners:
    # §3.1 passer state: the ball's y on the normal image, the angle between the ball and the
    # interceptor, the angles between the ball and the two receivers (omni camera); coarse bins.
    passer_0:
      max_modules: 2
      window: 10
      spawn_threshold: 0.1
      patience: 10
      min_experience: 500
      gamma: 0.7                # per simulated second
      q_init: 0.0
      epsilon: 0.2
      epsilon_min: 0.05
      epsilon_halflife: 3000
      state:
        - {obs: ball_v, edges: [-0.4, 0.2], hidden_when: ball_visible}
        - {angle: [ball_bearing, interceptor_bearing], edges: [-0.5, -0.15, 0.15, 0.5]}
        - {angle: [ball_bearing, left_bearing], edges: [-0.15, 0.15, 0.6]}
        - {angle: [ball_bearing, right_bearing], edges: [-0.6, -0.15, 0.15]}
    # §3.1 interceptor state: the passer's y on the normal image, the angle between the ball and
    # the passer, the angles between the ball and the two receivers (omni camera).
    interceptor_0:
      max_modules: 2
      window: 10
      spawn_threshold: 0.1
      patience: 10
      min_experience: 500
      gamma: 0.7
      q_init: 0.0
      epsilon: 0.2
      epsilon_min: 0.05
      epsilon_halflife: 3000
      state:
        - {obs: passer_v, edges: [-0.3, 0.3], hidden_when: passer_visible}
        - {angle: [ball_bearing, passer_bearing], edges: [-0.3, -0.1, 0.1, 0.3]}
        - {angle: [ball_bearing, left_bearing], edges: [-1.5, -0.8, 0.0]}
        - {angle: [ball_bearing, right_bearing], edges: [0.0, 0.8, 1.5]}
logging:
  tensorboard: true
