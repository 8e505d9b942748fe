# Fig. 7, "multi-module, without schedule" (paper §2.5): the passer learns with primitive
# (xd, yd, wd) actions against the scripted interceptor, which blocks a random side every trial
# from the first trial on (750 trials; Fig. 7 "without scheduling").
# Run: mas train configs/pass3on1_multi_noschedule.yaml   (all four curves: mas reproduce fig7)
#
# Learner choices (the same in all four Fig. 7 configs but max_modules and the schedule; what each
# was measured to do: docs/reproduction.md, "The Fig. 7 learner's choices, as measured"):
# - reward: +1 for a successful pass, 0 otherwise (the paper gives the passer only a positive
#   reward, §2.3; with -1 for an interception the passer learns to avoid the ball: draws are 0).
# - hold 30: an action is kept while the abstract state does not change (up to 30 decisions of
#   100 ms): transitions are state changes, the remedy of Asada et al. for the state-action
#   deviation of coarse states; it also makes the window of the gate informative.
# - exploration: epsilon 0.3 decaying with the acting module's experience n to 0.02
#   (0.02 + 0.28 * 3000 / (3000 + n)); a newly assigned module explores afresh.
# - gamma 0.7 per simulated second (semi-Markov discount), q_init 0 (optimism explored too
#   slowly with 27 actions).
# - gate and module assignment: window 5 transitions (about a fifth of a trial: the gate must
#   switch within a trial in stage 3, and a longer window keeps the previous trial's module
#   selected). A transition is unexplained when the selected module's geometric-mean predictive
#   likelihood over the window is < 0.002, novel (s, a) included (min_visits 0: with the
#   interceptor's side visible in the state, a new side shows up mostly as novel states); 25
#   unexplained among the last 50 transitions assign a new module (patience 25, patience_window
#   50: a count, not a run, which the sporadic runs of novel states of a module still exploring
#   also make); only once every module has learned 4000 transitions (~150 trials: before that
#   novelty is everywhere); the new module stays selected for 3000 transitions (~115 trials) so
#   that it can compete with the old one, trained on far more data.
# - at most 2 modules: one per interceptor side.
# - learn_by episode: the gate picks the acting module step by step, but with two modules a trial's
#   transitions are learned when it ends, by the module whose model predicts the whole trial best
#   (mas.modular_agent; with one module, and while a new one is locked in, learning is step by step,
#   so the monolithic runs and stage 1 are the same either way). By step (the paper's), the module
#   kept from the previous trial learned a trial's first transitions before the gate turned to the
#   other side's module, and drifted towards predicting both sides.
# - act_on mixture, clear_window_each_episode: each trial starts with an empty window, and the
#   passer acts greedily on both modules' Q weighted by their responsibilities (softmax of the
#   window scores: the posterior over the two sides), so until the trial shows its side it hedges
#   between them (mas.modular_agent). With the window kept from the previous trial and the selected
#   module acting, that trial's module played the first steps. With one module neither changes what
#   is learned or done.
# - selection hard (the schema default, the paper's: the best-predicting module acts and learns).
experiment: multi_noschedule
seed: 0
trials: 750
game:
  name: pass3on1_v1     # calibrated (docs/calibration.md); v0: --set game.name=pass3on1_v0
  options:
    passer_actions: primitive   # 27 actions: (xd, yd, wd) in {-v, 0, v} x {-v, 0, v} x {-w, 0, w}
    interceptor: random         # a random side from the first trial (no schedule)
    reward_failure: 0.0         # the passer is rewarded for successes only (paper §2.3)
algo:
  name: modular
  learners:
    passer_0:
      max_modules: 2            # modules are assigned automatically, up to this many
      window: 5
      spawn_threshold: 0.002
      patience: 25
      patience_window: 50
      min_experience: 4000
      min_visits: 0
      spawn_lock: 3000
      gamma: 0.7                # per simulated second
      q_init: 0.0
      epsilon: 0.3
      epsilon_min: 0.02
      epsilon_halflife: 3000
      hold: 30
      learn_by: episode         # (see above)
      act_on: mixture           # (see above)
      clear_window_each_episode: true   # (see above)
      # §2.4: the ball's centroid on the normal image (u: 4 bins + not seen; v: 3 bins), the angle
      # between the ball and the interceptor (5), the angles between the ball and the receivers
      # (4 each), all from the omni camera: 6*3*5*4*4 = 1440 states.
      state:
        - {obs: ball_u, edges: [-0.5, -0.15, 0.15, 0.5], hidden_when: ball_visible}
        - {obs: ball_v, edges: [-0.4, 0.2]}
        - {angle: [ball_bearing, interceptor_bearing], edges: [-0.6, -0.2, 0.2, 0.6]}
        - {angle: [ball_bearing, left_bearing], edges: [-0.15, 0.15, 0.5]}
        - {angle: [ball_bearing, right_bearing], edges: [-0.5, -0.15, 0.15]}
logging:
  tensorboard: true
