# Fig. 7, "multi-module, with schedule" (paper §2.3-2.5): the passer learns with primitive
# (xd, yd, wd) actions against the scripted interceptor: it blocks the right pass way for 250
# trials, the left one for 250, then a random side every trial (250 more).
# Run: mas train configs/pass3on1_multi_schedule.yaml   (all four curves: mas reproduce fig7)
#
# Learner choices (the same in all four Fig. 7 configs but max_modules and the schedule):
# - reward: +1 for a successful pass, 0 otherwise (the paper gives the passer only a positive
#   reward, §2.3; with -1 for an interception the passer learns to avoid the ball: draws are 0).
# - hold 30: an action is kept while the abstract state does not change (up to 30 decisions of
#   100 ms): transitions are state changes, the remedy of Asada et al. for the state-action
#   deviation of coarse states; it also makes the window of the gate informative.
# - exploration: epsilon 0.3 decaying with the acting module's experience n to 0.02
#   (0.02 + 0.28 * 3000 / (3000 + n)); a newly assigned module explores afresh.
# - gamma 0.7 per simulated second (semi-Markov discount), q_init 0 (optimism explored too
#   slowly with 27 actions).
# - gate and module assignment (chosen from the window fits of a mature module, seed 0):
#   window 5 transitions (about a fifth of a trial: the gate must switch within a trial in
#   stage 3; with 20 the previous trial's transitions kept the wrong module selected, it learned
#   the other side too and took over both). A transition is unexplained when the selected
#   module's geometric-mean predictive likelihood over the window is < 0.002, novel (s, a)
#   included (min_visits 0: with the interceptor's side visible in the state, a new side shows
#   up mostly as novel states); 25 unexplained among the last 50 transitions assign a new
#   module (patience 25, patience_window 50: a count, not a run; 10 in a row also fired on the
#   sporadic runs of novel states of a stage-1 module still exploring, and assigned the second
#   module before the side switch, at trials 145-239, in 12 of 20 seeds of multi + schedule;
#   25 of 50 assigned it at trials 250-256 in 19 of 20, once at 211); only once every module has
#   learned 4000 transitions (~150 trials: before that novelty is everywhere); the new module
#   stays selected for 3000 transitions (~115 trials) so that it can compete with the old one
#   (with 1500 the old module, trained on far more data, won new-side trials back once the lock
#   ended and learned them, e.g. 67 % of the left side's stage-3 transitions in seed 0; multi +
#   schedule ended stage 2 at 37.9 % and scored 50.3 % in stage 3, against 53.5 % and 52.3 % with
#   3000, 20 seeds).
# - at most 2 modules: with 4 (and window 20), a third module was assigned at the onset of
#   stage 3.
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
#   module acting, that trial's module played the first steps: in stage 3 of multi + schedule a
#   trial after one of the other side succeeded 53.2 % of the time, after one of the same side
#   66.4 % (seeds 0-39, fig7.md); with both settings 62.6 and 62.7 %. Stage 3 rose from 59.6 to
#   62.6 % (paired standard error 1.8; +5.6 over seeds 0-19, +0.5 over seeds 20-39); the end of
#   stage 2 fell from 54.9 to 48.7 % (hedging on the left side's trials too). Either setting
#   alone did less (seeds 0-5: clearing only 60.4 %, mixing only 58.5 %, neither 58.1 %, both
#   63.7 %). With one module neither changes what is learned or done.
# - selection hard (the schema default, the paper's: the best-predicting module is selected; it
#   learns, and without act_on mixture it acts). Seeds 0-39, stage 3 (mas reproduce fig7 --seeds
#   40): 62.6 % (standard error 1.6) against mono + schedule's 52.6 % (2.4): +10.0, short of the
#   +15 asked; seeds 0-19 gave +16.2 (mono 48.5 %), seeds 20-39 +3.8 (mono 56.7 %). By episode
#   with the window kept and the selected module acting 59.6 % (1.3); by step 52.3 % (1.9, seeds
#   0-19). The most-selected module of a stage-3 trial is the other side's in 3.4 % of trials
#   (6.7 % with the window kept, 18.7 % by step); the side's own module succeeds 63.7 % of the
#   time. A gate told each trial's side before it starts would reach 69.7 %, one told at the
#   trial's fourth decision 67.5 % (mas bench gate_oracle, 40 seeds): the trial's first
#   transitions barely tell the sides apart, and that is where the rest of the gap is (README).
#   By step the
#   gate kept the previous trial's module into the next: the first three transitions of a trial
#   are predicted alike by both modules (the own one better in 40-63 % of them, seeds 0-3), so
#   38-57 % of stage-3 trials started on the other side's module. Soft selection (MOSAIC: act on
#   the responsibility-mixed Q, train every module by its responsibility; --set
#   algo.learners.passer_0.selection=soft --set algo.learners.passer_0.learn_by=step) scores
#   56.3 % (2.3). By step, clearing the window at each episode start, or a window of 3 or 10, did
#   not help (with spawn_lock 1500: 49.3, 51.3, 42.4 against 50.3 %).
experiment: multi_schedule
seed: 0
trials: 750
game:
  name: pass3on1
  options:
    passer_actions: primitive   # 27 actions: (xd, yd, wd) in {-v, 0, v} x {-v, 0, v} x {-w, 0, w}
    interceptor: schedule       # right 250 trials, left 250, then random
    schedule_stage: 250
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
