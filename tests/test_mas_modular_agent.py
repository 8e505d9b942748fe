"""ModularAgent: selection follows the generating dynamics, module assignment happens after a regime
change (and only then), restriction, soft responsibilities, and the monolithic case."""
import math

import numpy as np
import pytest

from mas import ModularAgent, Transition
from mas.selection import ReliabilityWindow, choose
from mas.synthetic import TabularMDP

S, A = 8, 2
WINDOW, PATIENCE = 10, 10
LEFT = TabularMDP.ring(S, A, direction=+1, noise=0.05)    # "interceptor blocks left"
RIGHT = TabularMDP.ring(S, A, direction=-1, noise=0.05)   # "interceptor blocks right"


def make_agent(**kw):
    kw.setdefault("max_modules", 3)
    kw.setdefault("min_experience", 100)
    return ModularAgent(S, A, window=WINDOW, patience=PATIENCE, gamma=0.9, **kw)


def feed(agent, mdp, n, rng):
    return [agent.observe(*t) for t in mdp.transitions(n, rng)]


def two_module_agent(rng, **kw):
    agent = make_agent(**kw)
    feed(agent, LEFT, 1500, rng)
    feed(agent, RIGHT, 1500, rng)
    assert agent.n_modules == 2
    return agent


@pytest.mark.parametrize("patience_window", [None, 2 * PATIENCE])
def test_stationary_data_keeps_one_module_then_switch_assigns_a_second(patience_window):
    rng = np.random.default_rng(0)
    agent = make_agent(patience_window=patience_window)
    feed(agent, LEFT, 3000, rng)
    assert agent.n_modules == 1 and agent.spawn_steps == []
    assert agent.reliabilities()[0] > 0.5
    feed(agent, RIGHT, 200, rng)
    assert agent.n_modules == 2                       # and no third module for the same regime
    delay = agent.spawn_steps[0] - 3000
    assert PATIENCE - 1 <= delay <= WINDOW + PATIENCE
    assert agent.selected == 1
    assert agent.modules[1].experience > 150          # the new module learns the new regime
    assert agent.modules[0].experience <= 3000 + WINDOW   # the old one was barely touched by it


def test_new_module_is_kept_selected_for_spawn_lock_steps():
    rng = np.random.default_rng(9)
    agent = make_agent(spawn_lock=15)
    feed(agent, LEFT, 1500, rng)
    for t in RIGHT.transitions(100, rng):
        agent.observe(*t)
        if agent.n_modules == 2:
            break
    assert agent.n_modules == 2 and agent.selected == 1
    back = feed(agent, LEFT, 60, rng)                   # the old regime returns at once
    assert back[:14] == [1] * 14                        # the young module keeps the gate a while
    assert back[-30:].count(0) >= 27                   # then the gate returns to the old module


def test_selection_switches_to_the_module_that_generated_the_data():
    rng = np.random.default_rng(1)
    agent = two_module_agent(rng)
    for block in range(6):
        mdp, want = (LEFT, 0) if block % 2 == 0 else (RIGHT, 1)
        selected = feed(agent, mdp, 60, rng)
        assert all(k == want for k in selected[WINDOW:]), (block, selected)
    assert agent.n_modules == 2
    # the window log-likelihood of the generating module is far higher
    scores = agent.scores()
    assert scores[1] - scores[0] > 20


def scripted_fits(agent, verdicts: str):
    """Make the window fit of every transition follow ``verdicts`` ("U" unexplained, "E" explained), on
    the Python step (the compiled one computes the fit itself; the equality tests below cover it)."""
    agent.compiled = False
    fits = iter(verdicts)
    agent._window.fit = lambda k, min_known: -math.inf if next(fits) == "U" else 0.0


def test_patience_counts_unexplained_transitions_within_its_window():
    """patience 4: in a row by default; of the last 6 with patience_window 6. Runs of two unexplained
    transitions never assign a module in a row, but their count within 6 steps does, at the 4th; the
    new module learns the current run (steps 3, 4), the old one every explained transition and the
    released run (0, 1)."""
    verdicts = "UUEUUEUU"
    rng = np.random.default_rng(4)
    data = list(LEFT.transitions(len(verdicts), rng))
    for window, spawns in ((None, []), (6, [4])):
        agent = ModularAgent(S, A, max_modules=2, window=WINDOW, patience=4, patience_window=window,
                             min_experience=0)
        scripted_fits(agent, verdicts)
        for t in data[:5]:
            agent.observe(*t)
        assert agent.spawn_steps == spawns
        if spawns:
            assert agent.n_modules == 2 and agent.selected == 1
            assert agent.modules[1].experience == 2 and agent.modules[0].experience == 3
        else:
            assert agent.n_modules == 1 and agent.streak == 2 and agent.modules[0].experience == 3


def test_unexplained_transitions_out_of_the_window_no_longer_count():
    agent = ModularAgent(S, A, max_modules=2, window=WINDOW, patience=3, patience_window=4, min_experience=0)
    scripted_fits(agent, "UUEEUUEEUU")       # never 3 within 4 steps
    for t in LEFT.transitions(10, np.random.default_rng(5)):
        agent.observe(*t)
    assert agent.n_modules == 1 and agent._unexplained == [8, 9]
    back = ModularAgent.from_snapshot(agent.export())   # the count survives a snapshot round trip
    assert back._unexplained == [8, 9] and back.patience_window == 4


def test_patience_window_shorter_than_patience_is_refused():
    with pytest.raises(ValueError, match="patience_window"):
        ModularAgent(S, A, patience=5, patience_window=4)


def test_no_module_before_enough_experience():
    rng = np.random.default_rng(2)
    agent = make_agent(min_experience=500)
    feed(agent, LEFT, 200, rng)
    for t in RIGHT.transitions(600, rng):
        agent.observe(*t)
        if agent.modules[0].experience < 500:
            assert agent.n_modules == 1
    fresh = make_agent(min_experience=50)             # early, badly predicted data spawns nothing
    feed(fresh, TabularMDP.ring(S, A, noise=0.9), 49, rng)
    assert fresh.n_modules == 1


def test_monolithic_agent_never_spawns():
    rng = np.random.default_rng(3)
    agent = make_agent(max_modules=1)
    feed(agent, LEFT, 1000, rng)
    feed(agent, RIGHT, 1000, rng)
    assert agent.n_modules == 1 and agent.modules[0].experience == 2000


def test_an_agent_that_leaves_assignment_to_the_learner_learns_but_never_spawns():
    """A distributed rollout worker's copy (``assign_modules = False``): the regime change that makes
    a normal agent assign a module leaves it with one module that learns every transition; the
    switch is not part of its snapshot (a role of the copy, not learned state)."""
    rng = np.random.default_rng(0)
    agent = make_agent()
    agent.assign_modules = False
    feed(agent, LEFT, 3000, rng)
    feed(agent, RIGHT, 200, rng)
    assert agent.n_modules == 1 and agent.spawn_steps == [] and agent.modules[0].experience == 3200
    assert ModularAgent.from_snapshot(agent.export()).assign_modules is True


def test_restrict_fixes_the_gate_and_frozen_learning():
    rng = np.random.default_rng(4)
    agent = two_module_agent(rng)
    agent.learning = False
    before = [m.experience for m in agent.modules]
    agent.restrict([0])
    assert set(feed(agent, RIGHT, 50, rng)) == {0}
    agent.restrict([1])
    assert agent.selected == 1
    assert set(feed(agent, LEFT, 50, rng)) == {1}
    agent.restrict(None)
    assert feed(agent, RIGHT, 30, rng)[-1] == 1
    assert [m.experience for m in agent.modules] == before
    with pytest.raises(IndexError):
        agent.restrict([2])


def test_acting_uses_the_selected_modules_policy():
    rng = np.random.default_rng(5)
    agent = two_module_agent(rng)
    feed(agent, LEFT, 30, rng)
    # LEFT rewards entering state 0: from state 6, action 1 moves +2 -> 0
    assert agent.selected == 0 and agent.act(6) == 1
    feed(agent, RIGHT, 30, rng)
    assert agent.selected == 1 and agent.act(2) == 1   # RIGHT: 2 - 2 -> 0


def test_soft_responsibilities():
    rng = np.random.default_rng(6)
    agent = two_module_agent(rng, selection="soft", temperature=5.0)
    feed(agent, RIGHT, 40, rng)
    resp = agent.responsibilities()
    assert sum(resp) == pytest.approx(1.0)
    assert resp[1] > 0.99 and agent.selected == 1
    assert agent.act(2) == 1
    assert choose([-1.0, -2.0], [0, 1], 1, "soft", 1.0)[1] == pytest.approx(
        [1 / (1 + math.exp(-1)), math.exp(-1) / (1 + math.exp(-1))])
    assert choose([-1.0, -1.0], [0, 1], 1, "hard", 1.0) == (1, [0.0, 1.0])   # ties keep current


def test_reliability_and_prediction_error_are_logged_numbers():
    rng = np.random.default_rng(7)
    agent = make_agent()
    assert agent.reliabilities() == [0.0]
    feed(agent, LEFT, 500, rng)
    rel = agent.reliabilities()
    assert len(rel) == agent.n_modules == 1 and 0.5 < rel[0] <= 1.0
    assert 0.0 <= agent.last_prediction_error <= 1.0
    agent.new_episode(clear_window=True)
    assert agent.reliabilities() == [0.0]
    model = agent.modules[0].model
    n_before = model.visits(3, 1)
    agent.observe(3, 1, 1.0, None, 2.0, True)                # episode end: s2 may be None
    assert model.visits(3, 1) == n_before + 1
    assert model.successors(3 * A + 1)[model.terminal] == 1.0


def test_unexplored_states_are_not_a_regime_change():
    """Novel (s,a) are predicted badly by every module but are no evidence for a new situation."""
    rng = np.random.default_rng(8)
    s = np.arange(40)[:, None, None]
    a = np.arange(A)[None, :, None]
    size = np.where(s < 8, 8, 32)                             # an 8-state ring and a 32-state ring
    base = np.where(s < 8, 0, 8)
    succ = base + (s - base + a + 1) % size
    mdp = TabularMDP(succ, np.ones(succ.shape), 0.0, noise=0.0)
    agent = ModularAgent(40, A, max_modules=3, window=WINDOW, patience=PATIENCE, min_experience=100)
    for t in mdp.transitions(1000, rng, s0=0):                # only the small ring
        agent.observe(*t)
    novel = [agent.observe(*t) for t in mdp.transitions(400, rng, s0=8)]
    assert (agent.modules[0].model.n[8:] >= 2).mean() > 0.8  # the big ring got explored
    assert agent.n_modules == 1 and set(novel) == {0}


def test_window_fit_uses_known_entries_only():
    w = ReliabilityWindow(4)
    w.rescore(0, None, 2.0)                                   # empty window: no module data needed
    for ll, known in [(-10.0, False), (-1.0, True), (-3.0, True), (-20.0, False)]:
        w.push(Transition(0, 0, 0.0, 1), [(ll, known)])
    assert w.fit(0, 2) == pytest.approx(-2.0)
    assert w.fit(0, 3) is None                                # too few known entries for a verdict
    assert w.scores() == [pytest.approx(-34.0)]
    assert w.reliabilities() == [pytest.approx(math.exp(-34.0 / 4))]
    w.push(Transition(0, 0, 0.0, 1), [(-5.0, True)])                            # the oldest entry drops out
    assert len(w) == 4 and w.fit(0, 3) == pytest.approx(-3.0)


def _state(agent):
    """Everything observe touches, bit for bit (tables, window, gate state)."""
    out = [agent.selected, agent.lock, agent.streak, agent.steps, list(agent.spawn_steps), list(agent.resp),
           [tuple(t) for t in agent._pending], [tuple(t) for t in agent._held], agent.n_modules, repr(agent.last_prediction_error),
           list(agent._unexplained)]
    w = agent._window
    out += [w.transitions, w.scores(), w.export()["known"]]
    for m in agent.modules:
        model, planner = m.model, m.planner
        out += [model.total, model._n_ent, model._stats.tobytes(), model._heads.tobytes(),
                model._ent[:model._n_ent].tobytes(), model._cnt[:model._n_ent].tobytes(), planner._F.tobytes(),
                planner._I.tobytes(), planner._heap[:planner.pending()].tobytes(), planner.backups]
    return out


def _compiled_vs_python_data(done_p, rng):
    """Transitions through module assignment, held transitions, the spawn lock, entry-table growth, tied
    window scores (states no module has seen, learning off), a restriction and frozen learning."""
    left = TabularMDP.ring(S, A, direction=+1, noise=0.3, p_done=done_p)
    right = TabularMDP.ring(S, A, direction=-1, noise=0.3, p_done=done_p)
    unseen = [t._replace(s=t.s + S, s2=t.s2 + S) for t in left.transitions(100, rng)]
    data = (left.transitions(700, rng) + right.transitions(500, rng) + unseen + left.transitions(200, rng)
            + right.transitions(200, rng))
    data = [t._replace(r=float(rng.normal()), tau=float(rng.uniform(0.01, 2.0))) for t in data]
    events = {1200: ("learning", False), 1300: ("learning", True), 1500: ("restrict", [0]),
              1600: ("learning", False)}
    return data, events


def _pair(n=2, patience_window=None, learn_by="step"):
    agents = [ModularAgent(2 * S, A, max_modules=3, min_experience=100, window=WINDOW, patience=PATIENCE,
                           patience_window=patience_window, gamma=0.9, learn_by=learn_by) for _ in range(n)]
    agents[-1].compiled = False
    return agents


def _apply(agents, event):
    what, arg = event
    for agent in agents:
        if what == "learning":
            agent.learning = arg
        elif what == "restrict":
            agent.restrict(arg)


@pytest.mark.parametrize("patience_window", [None, 2 * PATIENCE])
@pytest.mark.parametrize("done_p", [0.0, 0.05])
@pytest.mark.parametrize("learn_by", ["step", "episode"])
def test_compiled_observe_equals_the_python_step(done_p, patience_window, learn_by):
    """Hard selection's one-call step (mas._agent_kernel) against the Python step: every table, the
    window and the gate state (the held transitions included) agree bit for bit after every transition,
    and after each end_episode (every 37 transitions)."""
    rng = np.random.default_rng(3)
    data, events = _compiled_vs_python_data(done_p, rng)
    fast, slow = _pair(patience_window=patience_window, learn_by=learn_by)
    ties = handed = 0
    for k, t in enumerate(data):
        if k in events:
            _apply((fast, slow), events[k])
        if k % 37 == 36:
            learner = fast.end_episode()
            assert learner == slow.end_episode()
            handed += learner is not None
        assert fast.observe(*t) == slow.observe(*t)
        assert _state(fast) == _state(slow), f"transition {k}"
        ties += len(set(fast.scores())) < fast.n_modules
    assert fast.n_modules >= 2 and len(fast.spawn_steps) >= 1 and fast.selected == 0
    assert ties > 50                                    # the tie rule (keep the current module) was exercised
    assert (handed > 5) == (learn_by == "episode")      # (and the kernel held transitions)


@pytest.mark.parametrize("patience_window, learn_by", [(None, "step"), (2 * PATIENCE, "step"), (None, "episode")])
@pytest.mark.parametrize("done_p", [0.0, 0.05])
def test_observe_many_equals_observing_one_by_one(done_p, patience_window, learn_by):
    """observe_many (whole sequences in compiled calls, back to Python for assignment and growth) against
    the Python step, in chunks of random length ("episodes"), events between chunks (learning by episode:
    the held transitions too, and every other chunk ends its episode)."""
    rng = np.random.default_rng(4)
    data, events = _compiled_vs_python_data(done_p, rng)
    fast, slow = _pair(patience_window=patience_window, learn_by=learn_by)
    cuts = sorted(set(rng.integers(1, len(data), size=120).tolist()) | set(events) | {len(data)})
    start = 0
    for stop in cuts:
        if start in events:
            _apply((fast, slow), events[start])
        chunk = [(s, a, r, None if done else s2, tau, done) for s, a, r, s2, tau, done in data[start:stop]]
        fast.observe_many(chunk)
        for t in chunk:
            slow.observe(*t)
        assert _state(fast) == _state(slow), f"transitions {start}..{stop}"
        if len(chunk) % 2:
            assert fast.end_episode() == slow.end_episode()
        start = stop
    assert fast.n_modules >= 2
    ok = (0, 0, 0.0, 1, 1.0, False)
    for bad in [(0, 0, 0.0, 2 * S, 1.0, False), (0, 0, 0.0, None, 1.0, False), (2 * S, 0, 0.0, 1, 1.0, False),
                (0.5, 0, 0.0, 1, 1.0, False), (0, A, 0.0, 1, 1.0, False), (0, 0, 0.0, 1, 0.0, False),
                (0, 0, 0.0, 1, float("nan"), True)]:
        with pytest.raises(ValueError, match="transition 1 "):
            fast.observe_many([ok, bad])
        assert _state(fast) == _state(slow)             # a bad row anywhere: nothing learned
    fast.observe_many(np.array([ok, (0, 0, 0.0, -1, 1.0, True)], dtype=float))   # rows as an array
    for t in [ok, (0, 0, 0.0, None, 1.0, True)]:
        slow.observe(*t)
    assert _state(fast) == _state(slow)


@pytest.mark.parametrize("episode_backups, learn_by", [(3, "step"), (None, "step"), (3, "episode")])
@pytest.mark.parametrize("clear_window", [False, True])
@pytest.mark.parametrize("done_p", [0.0, 0.05])
def test_replay_equals_new_episode_observe_replan_in_turn(done_p, clear_window, episode_backups, learn_by,
                                                          monkeypatch):
    """replay (batches of whole episodes in compiled calls: a distributed master) against the Python
    step fed each episode as the play loop feeds it (new_episode, observe each transition, replan),
    through module assignment, learning off, a restriction, and sweeps that grow the heap or rebuild
    the queue (both happen here, in the compiled replay's sweeps as well)."""
    from mas.planner import Planner

    sweep_stops = []
    finish = Planner._finish
    monkeypatch.setattr(Planner, "_finish", lambda self, r, limit: (sweep_stops.append((self, r, limit)),
                                                                    finish(self, r, limit))[1])
    rng = np.random.default_rng(7)
    data, events = _compiled_vs_python_data(done_p, rng)
    # one backup per transition: the queue outgrows 4 (S + 1) entries and is rebuilt
    fast, slow, plain = [ModularAgent(2 * S, A, max_modules=3, min_experience=100, window=WINDOW, patience=PATIENCE,
                                      patience_window=2 * PATIENCE, gamma=0.9, n_backups=1, learn_by=learn_by)
                         for _ in range(3)]
    slow.compiled = plain.compiled = False         # plain: replay's own Python path
    cuts = sorted(set(rng.integers(1, len(data), size=150).tolist()) | set(events) | {len(data)})
    episodes, start = [], 0
    for stop in cuts:
        episodes.append((start, [(s, a, r, None if done else s2, tau, done) for s, a, r, s2, tau, done
                                 in data[start:stop]]))
        start = stop
    batch: list = []
    for j, (first, rows) in enumerate(episodes + [(len(data), None)]):
        if (first in events or rows is None or len(batch) == 4) and batch:   # a batch ends before each event
            for agent in (fast, slow, plain):            # heaps just big enough: the sweeps must grow them
                for m in agent.modules:
                    m.planner._heap = m.planner._heap[:m.planner.pending() + 2 * S + 2].copy()
            for agent in (fast, plain):
                agent.replay([rows for _, rows in batch], clear_window=clear_window, episode_backups=episode_backups)
            for _, chunk in batch:
                slow.new_episode(clear_window=clear_window)
                for t in chunk:
                    slow.observe(*t)
                if slow.learning:
                    slow.end_episode()
                    slow.replan(episode_backups)
            assert _state(fast) == _state(slow) == _state(plain), f"episodes up to {j}"
            batch = []
        if rows is None:
            break
        if first in events:
            _apply((fast, slow, plain), events[first])
        batch.append((first, rows))
    # the compiled replay's own between-episode sweeps (a transition's has limit 1) stopped to grow the
    # heap, and, where they stop short of convergence, to rebuild the queue
    between = [r for planner, r, limit in sweep_stops if limit != 1 and any(planner is m.planner for m in fast.modules)]
    assert fast.n_modules >= 2 and -1 in between and (episode_backups is None or min(between) < -1)
    fast.replay([])                                       # nothing to learn
    with pytest.raises(ValueError, match="transition 0 "):
        fast.replay([[(0, 0, 0.0, 1, 1.0, False)], [(0, 0, 0.0, 2 * S, 1.0, False)]])
    assert _state(fast) == _state(slow)                   # a bad row in any episode: nothing learned


def test_bad_transitions_raise_and_change_nothing():
    agent = make_agent()
    feed(agent, LEFT, 50, np.random.default_rng(0))
    before = _state(agent)
    for bad, err in [((S, 0, 0.0, 1), "s="), ((0, A, 0.0, 1), "a="), ((0, 0, 0.0, S), "s2="),
                     ((0, 0, 0.0, 1, 0.0), "tau")]:
        with pytest.raises((IndexError, ValueError), match=err):
            agent.observe(*bad)
    assert _state(agent) == before
    agent.observe(0, 0, 0.0, None, 1.0, True)           # a terminal transition needs no s2
    assert _state(agent)[3] == before[3] + 1


# ------------------------------------------------------------------ learning by episode
def _modules_state(agent):
    return [(m.experience, m.model._stats.tobytes(), m.planner._F.tobytes()) for m in agent.modules]


@pytest.mark.parametrize("learn_by", ["step", "episode"])
def test_learning_by_episode_gives_the_episode_to_the_module_that_predicts_it(learn_by):
    """An episode of the right regime that starts with the left module selected: by step, the left
    module learns the transitions before the gate turns; by episode, nothing is learned until the
    episode ends, and then the right module learns all of it."""
    rng = np.random.default_rng(4)
    agent = two_module_agent(rng, learn_by=learn_by)        # module 0: LEFT, module 1: RIGHT
    agent.end_episode()
    feed(agent, LEFT, 30, rng)
    agent.end_episode()
    assert agent.selected == 0
    before = [m.experience for m in agent.modules]
    episode = RIGHT.transitions(40, rng)
    for t in episode:
        agent.observe(*t)
    assert agent.selected == 1                               # the gate turned within the episode
    during = [m.experience for m in agent.modules]
    learned = agent.end_episode()
    after = [m.experience for m in agent.modules]
    if learn_by == "step":
        assert learned is None and during == after
        assert after[0] > before[0] and sum(after) - sum(before) == 40     # the left module learned some
    else:
        assert during == before                              # held until the episode ended
        assert learned == 1 and after == [before[0], before[1] + 40]


def test_learning_by_episode_with_one_module_learns_by_step():
    """With one module there is no choice to make in hindsight: the same tables as learning by step."""
    agents = [make_agent(max_modules=1, learn_by=learn_by) for learn_by in ("step", "episode")]
    data = LEFT.transitions(600, np.random.default_rng(5))
    for agent in agents:
        for t in data:
            agent.observe(*t)
        assert agent.end_episode() is None
    assert _modules_state(agents[0]) == _modules_state(agents[1])


def test_learning_by_episode_picks_among_the_allowed_modules_only():
    rng = np.random.default_rng(6)
    agent = two_module_agent(rng, learn_by="episode")
    agent.end_episode()
    agent.restrict([0])
    feed(agent, RIGHT, 20, rng)
    assert agent.end_episode() == 0                          # not the right module, which the gate may not pick


def test_learning_by_episode_needs_hard_selection_and_a_known_mode():
    with pytest.raises(ValueError, match="learn_by='episode' needs hard selection"):
        make_agent(learn_by="episode", selection="soft")
    with pytest.raises(ValueError, match="learn_by must be 'step' or 'episode', got 'trial'"):
        make_agent(learn_by="trial")


def test_held_transitions_survive_a_snapshot():
    rng = np.random.default_rng(8)
    agent = two_module_agent(rng, learn_by="episode")
    agent.end_episode()
    feed(agent, RIGHT, 25, rng)
    copy = ModularAgent.from_snapshot(agent.export())
    assert copy.learn_by == "episode" and len(copy._held) == len(agent._held) == 25
    assert agent.end_episode() == copy.end_episode() == 1
    assert _modules_state(agent) == _modules_state(copy)


def test_replay_learns_by_episode_as_the_play_loop_does():
    """replay (a distributed master) against new_episode, observe each transition, end_episode, replan."""
    rng = np.random.default_rng(10)
    data = LEFT.transitions(1500, rng) + RIGHT.transitions(1500, rng) + LEFT.transitions(300, rng)
    episodes = [data[k:k + 30] for k in range(0, len(data), 30)]
    batch, loop = make_agent(learn_by="episode"), make_agent(learn_by="episode")
    batch.replay(episodes, episode_backups=50)
    for episode in episodes:
        loop.new_episode()
        for t in episode:
            loop.observe(*t)
        loop.end_episode()
        loop.replan(50)
    assert batch.n_modules == loop.n_modules == 2
    assert _modules_state(batch) == _modules_state(loop) and batch._held == loop._held == []


def test_acting_on_the_mixture_hedges_under_doubt_and_follows_the_evidence():
    """``act_on="mixture"``: greedy on the responsibility-weighted Q rows (the compiled act the same, draws
    included); the selected module's own action with ``"selected"``, while a new module is locked in, and
    under a restriction to one module."""
    from mas._agent_kernel import act_mixture
    from mas._rng import restore, state_of
    rng = np.random.default_rng(9)
    left, right = TabularMDP.ring(S, 3, direction=+1, noise=0.05), TabularMDP.ring(S, 3, direction=-1, noise=0.05)
    agent = ModularAgent(S, 3, max_modules=2, window=WINDOW, patience=PATIENCE, gamma=0.9, min_experience=100,
                         act_on="mixture")
    for mdp in (left, right):
        for t in mdp.transitions(1500, rng):
            agent.observe(*t)
    assert agent.n_modules == 2 and agent.lock == 0
    s = 3
    agent.modules[0].planner._Q[s] = [1.0, 0.0, 0.6]       # each module's best is the other's worst;
    agent.modules[1].planner._Q[s] = [0.0, 1.0, 0.6]       # action 2 is good under either

    def compiled(gen=None, e=0.0):
        st = state_of(gen if gen is not None else np.random.default_rng(0))
        w = agent._window
        a = act_mixture(tuple(m.arrays() for m in agent.modules), agent._allowed_or_all(), w._ll, w._pos, s, 3, e,
                        st, agent._consts[11])                  # (the temperature as the play kernel reads it)
        if gen is not None:
            restore(st, gen)
        return int(a)

    agent.new_episode(clear_window=True)                     # no evidence: 1/2 each
    assert agent.act(s) == compiled() == 2
    agent._window.push(Transition(0, 0, 0.0, 1, 1.0, False), [(-0.1, True), (-5.0, True)])   # module 0's world
    assert agent.act(s) == compiled() == 0
    agent._window.push(Transition(0, 0, 0.0, 1, 1.0, False), [(-9.0, True), (-0.1, True)])
    assert agent.act(s) == compiled() == 1                   # scores -9.1 / -5.1: module 1's
    agent.new_episode(clear_window=True)
    agent._window.push(Transition(0, 0, 0.0, 1, 1.0, False), [(-1.0, True), (-1.3, True)])
    assert agent.act(s) == compiled() == 2                   # weights 0.57 / 0.43: still the hedge
    agent.temperature = 0.1
    assert agent.act(s) == compiled() == 0                   # sharper: module 0's
    agent.temperature = 1.0
    agent.restrict([1])
    assert agent.act(s) == compiled() == 1
    agent.restrict(None)
    agent.selected, agent.lock = 1, 5
    assert agent.act(s) == 1                                 # locked in: the new module acts alone
    agent.lock, agent.act_on = 0, "selected"
    assert agent.act(s) == 1 and agent.modules[1].planner.greedy(s) == 1
    agent.act_on = "mixture"
    agent.modules[1].planner._Q[s] = [1.0, 0.0, 1.0]          # ties in the mixture: drawn as act_one draws
    agent.modules[0].planner._Q[s] = [1.0, 0.0, 1.0]
    for seed in range(6):
        g1, g2 = np.random.default_rng(seed), np.random.default_rng(seed)
        assert agent.act(s, 0.3, g1) == compiled(g2, 0.3) and g1.bit_generator.state == g2.bit_generator.state
    with pytest.raises(ValueError, match="act_on"):
        ModularAgent(S, 3, act_on="best")
