# Table 1 (paper §3): passer and interceptor learn simultaneously from scratch with macro actions,
# 1500 trials, no schedule; each assigns up to two learning modules by itself.
#   passer_0:      0 turn left around the ball, 1 turn right around the ball, 2 approach and kick
#   interceptor_0: 0 block the pass way to the left receiver, 1 to the right one
# Then: mas reproduce table1 (or mas eval RUN --restrict passer_0=0 --restrict interceptor_0=0,1 ...).
#
# Learner choices (both agents): reward +1 / -1 (zero-sum, the game's default); exploration 0.2
# decaying with the acting module's experience to 0.05; gamma 0.7 per simulated second.
# Module assignment: window 20 transitions (one macro decision = 1/3 s); a transition is
# unexplained when the selected module's geometric-mean predictive likelihood over the window,
# novel (s, a) included (min_visits 0), is < 0.05 (macro transitions are far more predictable
# than primitive ones, hence the higher threshold than in the Fig. 7 configs); 15 in a row assign
# the second module, allowed once the first has learned 3000 transitions (~350 trials); the new
# module stays selected for 1000 transitions (~120 trials). What they gave: docs/reproduction.md.
experiment: duel1v1
seed: 0
trials: 1500
game:
  name: pass3on1_v1     # calibrated (docs/calibration.md); v0: --set game.name=pass3on1_v0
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
      window: 20
      spawn_threshold: 0.05
      patience: 15
      min_experience: 3000
      min_visits: 0
      spawn_lock: 1000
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
      window: 20
      spawn_threshold: 0.05
      patience: 15
      min_experience: 3000
      min_visits: 0
      spawn_lock: 1000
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
