"""The modular learning agent of the paper (§2.2, Figs. 3-4): several learning modules and a gate.

Per transition (``observe``):
1. every module scores it predictively (log P_k(s'|s,a) before learning it) into the window;
2. the gate selects the module that best predicts the window (``mas.selection``): hard argmax, or
   soft MOSAIC responsibilities;
3. only the selected module learns it (soft mode: every module with responsibility >= a minimum,
   with the responsibility as the count weight) and re-plans incrementally.

Module assignment rule (a new module for a new situation).  The window *fit* of the selected
module is its mean predictive log-likelihood over the window entries whose (s,a) it had visited at
least ``min_visits`` times (at least half the window must be such entries, else there is no
verdict).  A transition is *unexplained* when fit < log(spawn_threshold), i.e. the geometric-mean
probability the best module gives to what happened is below ``spawn_threshold``.  Once
``patience`` of the last ``patience_window`` transitions were unexplained (by default the window is
``patience``: that many in a row) a new module is created, trained on the current run of unexplained
transitions (they were held back from the old module, so it is not contaminated by the new regime)
and selected for the next ``spawn_lock`` transitions so it can gather experience before it must
compete.  An explained transition releases the held ones to the selected module; with a longer
``patience_window`` the earlier unexplained ones still count.  A count over a window tells a regime
change (nearly every transition unexplained, with the odd explained one between) from the sporadic
runs of novel states of a module still exploring, which a strict run length confuses with it.
Spawning is allowed only while ``n_modules < max_modules``, no restriction is active, and *every*
existing module has learned at least ``min_experience`` transitions: early in learning all models
predict badly, and the paper (§2.5) shows that assigning modules then yields inconsistent selection.
A monolithic agent is ``max_modules=1``.

Learning by episode (``learn_by="episode"``; hard selection).  The gate's choice at a step rests on the
last few transitions, and the first ones of an episode are often predicted alike by every module, so the
previous episode's module acts, and learns, until the evidence turns: a module then learns some of the
other situation's transitions and drifts towards predicting both.  With ``"episode"``, once there are
several modules and no newly assigned one is locked in, the transitions a module would learn are held
until ``end_episode``, which gives them all to the module whose model (as it was during the episode)
predicts the held sequence best: the gate's hard choice over the whole episode, in hindsight.  Selection,
acting and module assignment go on step by step as with ``"step"``; with one module, or while a new one is
locked in, it learns step by step.  Episodes then play on tables frozen since the last one ended.

Acting on the mixture (``act_on="mixture"``; hard selection).  Early in an episode the window cannot yet
tell the modules apart (or, kept from the previous episode, tells the previous situation), and the
selected module's greedy action is the one for its own situation.  With ``"mixture"`` the action is
greedy on the Q of the modules the gate may pick, weighted by the responsibilities softmax(window score /
``temperature``): with temperature 1 the posterior over which module's situation this is, so an action
chosen under doubt is good in both (QMDP's rule), and once the evidence is in it is the best module's.
Selection itself (what ``selected``, learning and module assignment go by) stays hard; a newly assigned
module that is locked in acts alone.  Soft selection always acts on the mixture.

``restrict`` limits which modules the gate may pick (Table 1: a player fixed to LM0, LM1 or both);
``learning = False`` keeps selection running but freezes the tables (evaluation);
``assign_modules = False`` keeps learning but leaves module assignment to someone else: a rollout
worker of distributed training plays on tables that lack the latest trials, and there a run of
"unexplained" transitions is mostly the other workers' recent exploration missing from its copy,
not a new situation; the learner, replaying every trial in order, assigns modules (a role, not
part of the snapshot).

Hard selection steps in one compiled call (``mas._agent_kernel``: steps 1-3 for the common case,
tested bit-identical to the Python step); module assignment stays in Python.  ``compiled = False``
runs the Python step throughout.
"""
from __future__ import annotations

import math

import numpy as np

from mas._agent_kernel import DONE, ENDED, HELD, PYTHON, ROW, TRAINED, first_bad_row, observe_one, replay_seq
from mas._agent_kernel import exploration_rate as compiled_rate
from mas._rng import ArrayRNG
from mas._snapshot import check_index, expect
from mas.forward_model import Transition
from mas.matching import match_modules
from mas.module import LearningModule
from mas.planner import greedy_index
from mas.selection import ReliabilityWindow, choose, mixture_weights, score_transition

def exploration_rate(epsilon: float, epsilon_min: float | None, halflife: float, n: float) -> float:
    """The exploration rate of a module of experience ``n`` (transitions learned): epsilon_min +
    (epsilon - epsilon_min) * halflife / (halflife + n), so a newly assigned module explores afresh;
    ``epsilon`` itself when ``epsilon_min`` is None. ``mas._agent_kernel.exploration_rate`` compiled."""
    if epsilon_min is None:
        return epsilon
    return epsilon_min + (epsilon - epsilon_min) * halflife / (halflife + n)


def exploration(epsilon: float, epsilon_min: float | None = None, halflife: float = 1.0,
                out: np.ndarray | None = None) -> np.ndarray:
    """``exploration_rate``'s parameters as ``ModularAgent.observe_act`` takes them (written into ``out``
    if given: no array is made)."""
    params = (epsilon, math.nan if epsilon_min is None else epsilon_min, halflife)
    if out is None:
        return np.array(params, dtype=np.float64)
    out[:] = params
    return out


def _rows(transitions) -> list[list]:
    """Transitions as snapshot rows [s, a, r, s2, tau, done (0/1)]."""
    return [[t[0], t[1], t[2], t[3], t[4], int(t[5])] for t in transitions]


def _transitions(rows) -> list[Transition]:
    return [Transition(int(s), int(a), float(r), int(s2), float(tau), bool(d)) for s, a, r, s2, tau, d in rows]


_STATE = ("selected", "allowed", "learning", "streak", "lock", "steps", "spawn_steps",
          "last_prediction_error", "resp")


class ModularAgent:
    """Learning modules + reliability gate + automatic module assignment."""

    KIND = "ModularAgent"

    def __init__(self, n_states: int, n_actions: int, max_modules: int = 1, window: int = 10, *,
                 selection: str = "hard", temperature: float = 1.0, spawn_threshold: float = 0.1,
                 patience: int = 10, min_experience: float = 100.0, min_visits: float = 2.0,
                 spawn_lock: int | None = None, soft_min_weight: float = 0.01, patience_window: int | None = None,
                 learn_by: str = "step", act_on: str = "selected", **module_kwargs):
        if selection not in ("hard", "soft"):
            raise ValueError(f"selection must be 'hard' or 'soft', got {selection!r}")
        if learn_by not in ("step", "episode"):
            raise ValueError(f"learn_by must be 'step' or 'episode', got {learn_by!r}")
        if learn_by == "episode" and selection != "hard":
            raise ValueError("learn_by='episode' needs hard selection (soft selection trains every module)")
        self.learn_by, self.act_on = learn_by, act_on
        if max_modules < 1 or patience < 1 or not temperature > 0 or not 0 < spawn_threshold < 1:
            raise ValueError("need max_modules >= 1, patience >= 1, temperature > 0, 0 < spawn_threshold < 1")
        self.n_states, self.n_actions = int(n_states), int(n_actions)
        self.max_modules, self.selection, self.temperature = int(max_modules), selection, float(temperature)
        self.spawn_threshold, self.patience = float(spawn_threshold), int(patience)
        self.patience_window = int(patience if patience_window is None else patience_window)
        if self.patience_window < self.patience:
            raise ValueError(f"patience_window ({self.patience_window}) must be >= patience ({self.patience})")
        self.min_experience, self.min_visits = float(min_experience), float(min_visits)
        self.spawn_lock = int(window if spawn_lock is None else spawn_lock)
        self.soft_min_weight = float(soft_min_weight)
        self.module_kwargs = dict(module_kwargs)
        self._config = dict(max_modules=self.max_modules, window=int(window), selection=selection,
                            temperature=self.temperature, spawn_threshold=self.spawn_threshold,
                            patience=self.patience, patience_window=self.patience_window,
                            min_experience=self.min_experience,
                            min_visits=self.min_visits, spawn_lock=self.spawn_lock,
                            soft_min_weight=self.soft_min_weight, learn_by=learn_by, act_on=act_on,
                            **self.module_kwargs)
        self._log_threshold = math.log(self.spawn_threshold)
        self._min_known = (int(window) + 1) // 2
        self.modules: list[LearningModule] = [self._new_module()]
        self._window = ReliabilityWindow(window, self.max_modules)
        self._window.rescore(0, self.modules[0], self.min_visits)
        self.selected, self.allowed, self.learning = 0, None, True
        self.assign_modules = True
        self.streak, self.lock, self.steps = 0, 0, 0
        self._unexplained: list[int] = []         # steps of the unexplained transitions within patience_window
        self.spawn_steps: list[int] = []          # step counts at which modules were assigned
        self.last_prediction_error = math.nan     # 1 - P(s'|s,a) under the module that acted
        self.resp = [1.0]
        self._pending: list[Transition] = []
        self._held: list[Transition] = []         # learn_by="episode": this episode's, until end_episode
        self.compiled = True                      # hard selection's observe as one compiled call
        self._all_ids: dict[int, np.ndarray] = {}
        first = self.modules[0]
        gamma, theta, n_backups, prior = first.params()
        self._consts = np.array([self.min_visits, self._log_threshold, self._min_known, gamma, theta, n_backups,
                                 first.model._prior_each, prior, self.min_experience,
                                 1.0 if learn_by == "episode" else 0.0,
                                 1.0 if act_on == "mixture" and selection == "hard" else 0.0, self.temperature])
        self._n_ents = np.zeros(self.max_modules, dtype=np.int64)   # scratch of the compiled step
        self._totals = np.zeros(self.max_modules)
        self._backups = np.zeros(self.max_modules, dtype=np.int64)
        self._swept = np.zeros(self.max_modules, dtype=np.int64)

    def _new_module(self) -> LearningModule:
        return LearningModule(self.n_states, self.n_actions, **self.module_kwargs)

    # ------------------------------------------------------------- queries
    @property
    def fast_step(self) -> bool:
        """Whether each transition is observed in one compiled call (hard selection)."""
        return self.compiled and self.selection == "hard"

    @property
    def n_modules(self) -> int:
        return len(self.modules)

    @property
    def allowed(self) -> list[int] | None:
        """The modules the gate may choose (ascending), or None for all of them."""
        return self._allowed

    @allowed.setter
    def allowed(self, ids) -> None:
        self._allowed = None if ids is None else list(ids)
        self._allowed_ids = None if ids is None else np.array(self._allowed, dtype=np.int64)

    def reliabilities(self) -> list[float]:
        """Per module: geometric-mean predictive likelihood of the window's transitions (0 if empty)."""
        return self._window.reliabilities()

    def scores(self) -> list[float]:
        """Per module: window log-likelihood (the gate signal)."""
        return self._window.scores()

    def responsibilities(self) -> list[float]:
        return list(self.resp)

    # -------------------------------------------------------------- acting
    def act(self, s: int, epsilon: float = 0.0, rng=None) -> int:
        """Epsilon-greedy action of the selected module, or on the responsibility-mixed Q (soft selection,
        or ``act_on="mixture"``; not while a new module is locked in)."""
        s = check_index(s, self.n_states, "s")
        if epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        resp = self.resp
        if self.selection == "hard" or self.lock > 0:
            if self.act_on == "selected" or self.lock > 0 or len(self.modules) == 1:
                return self.modules[self.selected].planner.greedy(s, rng)
            resp = mixture_weights(self._window.scores(), self._candidates(), self.temperature)
        rows = [(w, m.planner.q_values(s)) for w, m in zip(resp, self.modules) if w > 0]
        if len(rows) == 1:
            return greedy_index(rows[0][1], rng)
        mixed = [sum(w * row[a] for w, row in rows) for a in range(self.n_actions)]
        return greedy_index(mixed, rng)

    # ------------------------------------------------------------ learning
    def observe(self, s, a, r, s2, tau: float = 1.0, done: bool = False) -> int:
        """Score, select, learn one transition; returns the selected module index.

        With ``done`` the transition ends in the absorbing terminal and ``s2`` is ignored (may be None).
        Hard selection runs as one compiled call (``mas._agent_kernel``) unless ``compiled`` is off.
        """
        s, a = check_index(s, self.n_states, "s"), check_index(a, self.n_actions, "a")
        r, tau, done = float(r), float(tau), bool(done)
        if done:
            s2 = -1 if s2 is None else int(s2)
        else:
            s2 = check_index(s2, self.n_states, "s2")
        if not tau > 0:
            raise ValueError(f"tau must be > 0, got {tau}")
        if self.fast_step:
            return self._observe_compiled(s, a, r, s2, tau, done)
        t = Transition(s, a, r, s2, tau, done)
        entries = [score_transition(m, t, self.min_visits) for m in self.modules]
        self.last_prediction_error = 1.0 - math.exp(entries[self.selected][0])
        self._window.push(t, entries)
        self._select()
        if self.learning:
            self._learn(t)
        self.steps += 1
        return self.selected

    def observe_act(self, s, a, r, s2, tau: float, done: bool, act: bool, explore: np.ndarray,
                    rng_state: np.ndarray) -> tuple[int, int]:
        """``observe`` the transition, then, with ``act`` (not ``done``), ``act(s2)`` at the exploration
        rate the selected module's experience gives (``explore`` = (epsilon, epsilon_min, halflife),
        epsilon_min nan for a constant rate: ``exploration_rate``), drawing from ``rng_state``, a numpy
        PCG64 state of ``mas._rng.state_of`` (advanced in place exactly as the Generator would be).

        The play loop's decision in its general form (``mas.play.Play`` compiles it for hard selection).
        Returns (the selected module, the action; -1 without ``act``)."""
        selected = self.observe(s, a, r, s2, tau, done)
        if not act or done:
            return selected, -1
        rate = float(compiled_rate(explore, self.modules[selected].experience))
        return selected, self.act(s2, rate, ArrayRNG(rng_state))

    def _allowed_or_all(self) -> np.ndarray:
        if self._allowed_ids is not None:
            return self._allowed_ids
        ids = self._all_ids.get(len(self.modules))
        if ids is None:
            ids = self._all_ids[len(self.modules)] = np.arange(len(self.modules), dtype=np.int64)
        return ids

    def _observe_compiled(self, s: int, a: int, r: float, s2: int, tau: float, done: bool) -> int:
        """``observe`` of hard selection in one kernel call; module assignment and table growth in Python."""
        modules, w, n_ents = self.modules, self._window, self._n_ents
        for k, m in enumerate(modules):
            n_ents[k] = m.model._n_ent
        selected, self.lock, ll, code, k, result = observe_one(
            tuple([m.arrays() for m in modules]), n_ents, w._t, w._ll, w._known, w._pos, self._allowed_or_all(),
            s, a, r, s2, self.n_states if done else s2, tau, done, self.selected, self.lock, self.learning,
            self._may_spawn(), len(self._pending), self._consts)
        self.last_prediction_error = 1.0 - math.exp(ll)
        self._set_selected(selected)
        if code == TRAINED:
            module = modules[k]
            module.model._n_ent = int(n_ents[k])
            module.model.total += 1.0
            module.planner._finish(result, module.planner.n_backups)
        elif code == PYTHON:
            self._learn(Transition(s, a, r, s2, tau, done))   # may assign a new module and select it
        elif code == HELD:
            self._held.append(Transition(s, a, r, s2, tau, done))
        self.steps += 1
        return self.selected

    def _set_selected(self, selected: int) -> None:
        if selected != self.selected:
            self.selected = selected
            self.resp = [0.0] * len(self.modules)
            self.resp[selected] = 1.0

    def observe_many(self, transitions) -> None:
        """``observe`` each transition in order, with the same result; hard selection runs the sequence
        in compiled calls (a learner replaying an episode).  ``transitions``: rows (s, a, r, s2, tau, done),
        s2 None (or -1) for a terminal one; all are checked before any is learned."""
        rows = self._checked_rows(transitions)
        if not self.fast_step:
            for s, a, r, s2, tau, done in rows.tolist():
                self.observe(int(s), int(a), r, int(s2), tau, bool(done))
            return
        self._replay_compiled(rows, np.array([len(rows)], dtype=np.int64), clear=False, sweep=False, limit=0)

    def replay(self, episodes, clear_window: bool = False, episode_backups: int | None = None) -> None:
        """Learn whole episodes as the play loop does: for each, ``new_episode(clear_window)``,
        ``observe_many(rows)`` and, when learning, ``end_episode()`` and ``replan(episode_backups)``, with the
        same result; hard selection runs them in compiled calls (a distributed master
        replaying a batch of trials).
        ``episodes``: one sequence of rows per episode (``observe_many``'s); all are checked first."""
        episodes = [self._checked_rows(rows) for rows in episodes]
        if not self.fast_step:
            for rows in episodes:
                self.new_episode(clear_window=clear_window)
                self.observe_many(rows)
                if self.learning:
                    self.end_episode()
                    self.replan(episode_backups)
            return
        if not episodes:
            return
        T = np.concatenate(episodes) if len(episodes) > 1 else episodes[0]
        limit = len(self.modules[0].planner._V) * 1_000_000 if episode_backups is None else int(episode_backups)
        self._replay_compiled(T, np.cumsum([len(rows) for rows in episodes]).astype(np.int64), clear=clear_window,
                              sweep=True, limit=limit)

    def _replay_compiled(self, T: np.ndarray, ends: np.ndarray, *, clear: bool, sweep: bool, limit: int) -> None:
        """``replay_seq`` over checked rows ``T`` cut into episodes at ``ends``; Python does what it hands back."""
        w, pos = self._window, np.zeros(3, dtype=np.int64)
        held, flushed = np.zeros(len(T)), 0   # learning by episode: the rows the kernel held

        def flush(upto: int) -> None:        # held rows before ``upto`` to the agent, in order
            nonlocal flushed
            if upto > flushed:
                self._hold_rows(T[flushed:upto][held[flushed:upto] != 0])
                flushed = upto

        while True:
            modules = self.modules
            K = len(modules)
            n_ents, totals, backups, swept = self._n_ents[:K], self._totals[:K], self._backups[:K], self._swept[:K]
            for k, m in enumerate(modules):
                n_ents[k], totals[k] = m.model._n_ent, m.model.total
            backups[:] = 0
            swept[:] = 0
            spawn_open = self.assign_modules and K < self.max_modules and self.allowed is None
            stop, selected, self.lock, ll, scored, code, k, result = replay_seq(
                tuple([m.arrays() for m in modules]), n_ents, totals, backups, swept, w._t, w._ll, w._known, w._pos,
                self._allowed_or_all(), T, ends, pos, clear, sweep, limit, self.selected, self.lock, self.learning,
                spawn_open, len(self._pending), self._consts, held)
            for m, ne, tot, bk, sw in zip(modules, n_ents.tolist(), totals.tolist(), backups.tolist(), swept.tolist()):
                m.model._n_ent, m.model.total = ne, tot
                m.planner.backups += bk + sw
            if scored:
                self.last_prediction_error = 1.0 - math.exp(ll)
            self._set_selected(selected)
            if stop == ROW:                # row pos[1] was scored and the module selected; Python finishes it
                self.steps += scored - 1   # (it counts once learned, as in observe)
                flush(pos[1])
                flushed = pos[1] + 1
                if code == PYTHON:
                    s, a, r, s2, tau, done = T[pos[1]].tolist()
                    self._learn(Transition(int(s), int(a), r, int(s2), tau, bool(done)))
                else:
                    modules[k].planner._finish(result, modules[k].planner.n_backups)
                self.steps += 1
                pos[1] += 1
                continue
            self.steps += scored
            if stop == ENDED:              # learning by episode: the episode's rows are done
                flush(pos[1])
                self.end_episode()
                continue
            if stop == DONE:
                flush(len(T))
                return
            modules[k].planner._finish(result, limit)   # module k's sweep needs a bigger heap or a new queue
            pos[2] += 1

    def _checked_rows(self, transitions) -> np.ndarray:
        if isinstance(transitions, np.ndarray):
            rows = np.ascontiguousarray(transitions, dtype=np.float64)   # read only: no copy if it is one
        else:
            rows = np.array([(s, a, r, -1 if s2 is None else s2, tau, done) for s, a, r, s2, tau, done in transitions],
                            dtype=np.float64)
        rows = rows.reshape(-1, 6)
        j = first_bad_row(rows, self.n_states, self.n_actions)
        if j >= 0:
            raise ValueError(f"transition {j} {rows[j].tolist()}: needs 0 <= s < {self.n_states}, 0 <= a < "
                             f"{self.n_actions}, 0 <= s2 < {self.n_states} unless done, tau > 0 (integer indices)")
        return rows

    def _candidates(self) -> list[int]:
        return self.allowed if self.allowed is not None else list(range(len(self.modules)))

    def _select(self) -> None:
        if self.lock > 0:
            self.lock -= 1
            return
        if len(self.modules) == 1:
            return
        self.selected, self.resp = choose(self._window.scores(), self._candidates(), self.selected,
                                          self.selection, self.temperature)

    def _may_spawn(self) -> bool:
        return (self.assign_modules and len(self.modules) < self.max_modules and self.allowed is None
                and all(m.experience >= self.min_experience for m in self.modules))

    def _learn(self, t: Transition) -> None:
        if self._may_spawn():
            fit = self._window.fit(self.selected, self._min_known)
            if fit is not None and fit < self._log_threshold:
                self.streak += 1
                self._pending.append(t)
                first = self.steps - self.patience_window      # the steps of the window: first + 1 .. steps
                self._unexplained = [k for k in self._unexplained if k > first] + [self.steps]
                if len(self._unexplained) >= self.patience:
                    self._spawn()
                return
        self.streak = 0
        held, self._pending = self._pending, []
        for p in held:
            self._train(p)
        self._train(t)

    def _train(self, t: Transition) -> None:
        if self.learn_by == "episode" and len(self.modules) > 1 and self.lock == 0:
            self._held.append(t)
            return
        if self.selection == "hard" or self.lock > 0:
            self.modules[self.selected].observe(t)
            return
        for module, w in zip(self.modules, self.resp):
            if w >= self.soft_min_weight:
                module.observe(t, weight=w)

    def _spawn(self) -> None:
        module = self._new_module()
        for t in self._pending:
            module.observe(t)
        self.modules.append(module)
        k = len(self.modules) - 1
        self._window.rescore(k, module, self.min_visits)
        self.selected, self.resp = k, [0.0] * k + [1.0]
        self.lock, self.streak, self._pending, self._unexplained = self.spawn_lock, 0, [], []
        self.spawn_steps.append(self.steps)

    # ------------------------------------------------------------- control
    def restrict(self, module_ids=None) -> None:
        """Let the gate choose only among ``module_ids`` (None lifts the restriction)."""
        if module_ids is None:
            self.allowed = None
        else:
            ids = sorted({check_index(k, len(self.modules), "module id") for k in module_ids})
            if not ids:
                raise ValueError("restrict needs at least one module id (or None)")
            self.allowed = ids
        self.lock = 0
        self._select()

    def _hold_rows(self, rows: np.ndarray) -> None:
        """Hold checked rows (s, a, r, s2 (-1 terminal), tau, done) that a compiled step held, in order."""
        self._held += _transitions(rows.tolist())

    def end_episode(self) -> int | None:
        """``learn_by="episode"``: the transitions held this episode go to the module, among those the gate
        may pick, whose model predicts them best (the highest summed log-likelihood; ties to the lower
        index), which learns them in order. Returns that module, None if none were held."""
        if not self._held:
            return None
        held, self._held = self._held, []
        candidates = self._candidates()
        if not self.compiled:                 # the reference: one transition at a time
            fits = [self.modules[k].model.log_likelihood(held) for k in candidates]
            best = candidates[int(np.argmax(fits))]
            for t in held:
                self.modules[best].observe(t)
            return best
        terminal = self.n_states
        T = np.array([(t[0], t[1], t[2], terminal if t[5] else t[3], t[4]) for t in held], dtype=np.float64)
        fits = [self.modules[k].model.log_likelihood_rows(T) for k in candidates]
        best = candidates[int(np.argmax(fits))]
        self.modules[best].planner.learn_rows(T)
        return best

    def replan(self, max_backups: int | None = None) -> int:
        """Sweep every module's queue (to convergence by default, e.g. between episodes)."""
        return sum(m.replan(max_backups=max_backups) for m in self.modules)

    def new_episode(self, clear_window: bool = False) -> None:
        """Episode boundary hook: optionally forget the window so the gate judges the new episode afresh."""
        if clear_window:
            self._window.clear()

    # The compiled steps read these two from ``_consts`` (and snapshots from ``_config``): keep them in step.
    @property
    def act_on(self) -> str:
        return self._act_on

    @act_on.setter
    def act_on(self, value: str) -> None:
        if value not in ("selected", "mixture"):
            raise ValueError(f"act_on must be 'selected' or 'mixture', got {value!r}")
        self._act_on = value
        if hasattr(self, "_consts"):
            self._consts[10] = 1.0 if value == "mixture" and self.selection == "hard" else 0.0
            self._config["act_on"] = value

    @property
    def temperature(self) -> float:
        return self._temperature

    @temperature.setter
    def temperature(self, value: float) -> None:
        if not value > 0:
            raise ValueError(f"temperature must be > 0, got {value!r}")
        self._temperature = float(value)
        if hasattr(self, "_consts"):
            self._consts[11] = self._temperature
            self._config["temperature"] = self._temperature

    def buffers(self) -> list:
        """Its modules' large arrays: the memory a worker lends the next version it unpickles
        (``mas._pickling.reusing``), after which this agent must be dropped."""
        return [b for m in self.modules for b in m.buffers()]

    # ----------------------------------------------------------- snapshots
    def export(self) -> dict:
        state = {k: getattr(self, k) for k in _STATE}
        state["spawn_steps"], state["resp"] = list(self.spawn_steps), list(self.resp)
        state["allowed"] = None if self.allowed is None else list(self.allowed)
        state["unexplained"] = list(self._unexplained)
        return {"kind": self.KIND, "n_states": self.n_states, "n_actions": self.n_actions,
                "config": dict(self._config), "modules": [m.export() for m in self.modules],
                "window": self._window.export(), "state": state,
                "pending": _rows(self._pending), "held": _rows(self._held)}

    @classmethod
    def from_snapshot(cls, snapshot: dict) -> "ModularAgent":
        snap = expect(snapshot, cls.KIND)
        agent = cls(snap["n_states"], snap["n_actions"], **snap["config"])
        agent.modules = [LearningModule.from_snapshot(m) for m in snap["modules"]]
        agent._window.load(snap["window"])
        for k in _STATE:
            setattr(agent, k, snap["state"][k])
        # snapshots from before patience_window: the unexplained steps were the current streak
        agent._unexplained = [int(k) for k in snap["state"].get(
            "unexplained", range(agent.steps - agent.streak, agent.steps))]
        agent._pending = _transitions(snap["pending"])
        agent._held = _transitions(snap.get("held", []))   # (absent before learn_by)
        if not len(agent._window.scores()) == len(agent.modules) == len(agent.resp):
            raise ValueError(f"{cls.KIND} snapshot: window, modules and responsibilities disagree in size")
        if len(agent.modules) > agent.max_modules:
            raise ValueError(f"{cls.KIND} snapshot has {len(agent.modules)} modules, more than max_modules")
        # the compiled step plans every module with one setting: its config's
        if len({m.params() for m in agent.modules} | {LearningModule(1, 1, **agent.module_kwargs).params()}) > 1:
            raise ValueError(f"{cls.KIND} snapshot: modules planned with settings other than its config's")
        return agent

    def merge(self, other_snapshot: dict, match: str = "index") -> None:
        """Merge another agent's modules into ours (counts added, merged modules re-planned).

        ``match="index"`` pairs LMi with LMi (agents sharing circulated tables); ``"likelihood"``
        pairs modules by cross-likelihood (see ``mas.matching``).  Modules of the other agent
        without a partner are added while ``max_modules`` allows, else merged into the module
        that predicts them best.  Window scores are recomputed with the merged models.
        """
        snap = expect(other_snapshot, self.KIND, n_states=self.n_states, n_actions=self.n_actions)
        others = snap["modules"]
        pairs = match_modules([m.model for m in self.modules], [o["model"] for o in others], match,
                              self.max_modules - len(self.modules), self.spawn_threshold)
        for i, j in pairs:
            if i is None:
                self.modules.append(self._new_module())
                self.resp.append(0.0)
                i = len(self.modules) - 1
            self.modules[i].merge(others[j])
        for k, module in enumerate(self.modules):
            self._window.rescore(k, module, self.min_visits)
