"""The §4 two-layer system: view reconstruction, binarization, SMDP gate update, circulation, a short run."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import mas
from envs.offense5on4 import parallel_env
from mas.circulation import circulate, circulate_episode, merge_deltas
from mas.estimation import ObsLayout, pass_features, receive_features, reconstruct_view, shot_features
from mas.gate import Binarizer, Gate

ROOT = Path(__file__).resolve().parents[1]

# Everyone within the omni range of everyone, goals and posts included.
OFFENSE = [(0.0, 0.0, 0.0), (-1.5, 2.5, 0.0), (2.0, 2.0, 0.0), (2.0, -2.5, 0.0), (-1.5, -2.0, 0.0)]
DEFENSE = [(1.0, 1.0, 0.3), (1.2, -1.1, -2.0), (2.5, 0.4, 1.0), (-0.6, 1.5, 3.0)]
BALL = (0.0 + 0.25 + 0.12, 0.0)


def _scene(face_ball: bool, shift=(0.0, 0.0)):
    dx, dy = shift
    off = []
    for k, (x, y, th) in enumerate(OFFENSE):
        if k and face_ball:
            th = math.atan2(BALL[1] - y, BALL[0] - x)
        elif k:
            th = 0.7 * k - 1.0
        off.append((x + dx, y + dy, th))
    return {"offense": off, "defense": [(x + dx, y + dy, th) for x, y, th in DEFENSE],
            "ball": (BALL[0] + dx, BALL[1] + dy)}


def _obs(scene):
    env = parallel_env()
    obs, infos = env.reset(seed=0, options={"scene": scene})
    passer = next(a for a in env.agents if infos[a]["passer"])
    layout = ObsLayout(env.observation_names(passer))
    env.close()
    return obs, infos, passer, layout


@pytest.mark.parametrize("shift", [(0.0, 0.0), (-1.0, 1.0)])
def test_reconstruction_matches_the_simulators_view(shift):
    obs, infos, passer, L = _obs(_scene(face_ball=True, shift=shift))
    assert passer == "offense_0"
    idx = [*L.ball, *(j for p in L.receivers + L.defenders for j in p),
           *L.goal, *L.left_post, *L.right_post, *L.own_goal]
    for i, receiver in enumerate(infos[passer]["receivers"]):
        est = reconstruct_view(obs[passer], i, L)
        true = obs[receiver].astype(float)
        assert np.all(true[[p[1] for p in L.receivers + L.defenders]] < 12.0)  # all in range
        np.testing.assert_allclose(est[idx], true[idx], atol=2e-4, err_msg=f"receiver {i + 1} ({receiver})")
        np.testing.assert_allclose(receive_features(est, L), receive_features(true, L), atol=2e-4)


def test_reconstructed_features_do_not_need_the_receivers_heading():
    obs, infos, passer, L = _obs(_scene(face_ball=False))
    for i, receiver in enumerate(infos[passer]["receivers"]):
        est = reconstruct_view(obs[passer], i, L)
        np.testing.assert_allclose(receive_features(est, L), receive_features(obs[receiver], L), atol=2e-4)


def test_fast_estimate_equals_the_reconstructed_view():
    """Scene.seen_from (what the gate uses) gives the receive features of reconstruct_view, far objects included."""
    from mas.estimation import Scene

    env = parallel_env()
    L = ObsLayout(env.observation_names("offense_0"))
    rng = np.random.default_rng(0)
    checked = 0
    for ep in range(6):
        obs, infos = env.reset(seed=100 + ep)
        while env.agents and checked < 60:
            p = next(a for a in env.agents if infos[a]["passer"])
            sc = Scene(obs[p], L)
            for i in range(4):
                np.testing.assert_allclose(receive_features(sc.seen_from(i), L),
                                           receive_features(reconstruct_view(obs[p], i, L), L), atol=1e-6)
                checked += 1
            obs, _, _, _, infos = env.step({a: (int(rng.integers(5)) if a == p else 0) for a in env.agents})
    env.close()
    assert checked >= 40


def test_compiled_module_states_equal_the_python_features():
    """The gate's compiled per-decision states (mas.estimation_kernel) are the specification's, feature by feature."""
    from mas import estimation_kernel as kernel
    from mas.estimation import FeatureBins, Scene
    from trainers.algorithms.gate.behaviours import PASS_EDGES, RECV_EDGES, SHOT_EDGES

    env = parallel_env()
    L = ObsLayout(env.observation_names("offense_0"))
    pb, sb, rb = FeatureBins(PASS_EDGES), FeatureBins(SHOT_EDGES), FeatureBins(RECV_EDGES)
    args = (kernel.pairs(L), *kernel.packed_edges(pb), *kernel.packed_edges(sb), *kernel.packed_edges(rb))
    rng = np.random.default_rng(3)

    def reference(o):
        sc = Scene(o, L)
        return ([pb(pass_features(sc, i, L)) for i in range(4)] + [sb(shot_features(sc, L))]
                + [rb(receive_features(sc.seen_from(i), L)) for i in range(4)])

    observations = []
    for ep in range(4):
        obs, infos = env.reset(seed=200 + ep)
        while env.agents:
            observations += [obs[a] for a in env.agents if a.startswith("offense_")]
            obs, _, _, _, infos = env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents})
    env.close()
    # and random ones: every bearing anywhere, distances over the whole range (clipped ones included)
    for _ in range(300):
        o = observations[0].astype(np.float64).copy()
        for b, d in [L.ball, *L.receivers, *L.defenders, L.goal, L.left_post, L.right_post]:
            o[b], o[d] = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 12.0)
        observations.append(o)
    seen = set()
    out = np.zeros(9, dtype=np.int64)
    for o in observations:
        want = reference(o)
        kernel.behaviour_states(o, *args, True, out)
        assert out.tolist() == want
        out[:] = -1
        kernel.behaviour_states(o, *args, False, out)
        assert out[:5].tolist() == want[:5] and out[5:].tolist() == [-1] * 4   # no estimators: 5 states only
        seen.update((k, s) for k, s in enumerate(want))
    assert len(seen) > 100   # many different states of every module were compared, not one corner


def test_features_are_geometry():
    obs, infos, passer, L = _obs(_scene(face_ball=True))
    o = obs[passer]
    names = infos[passer]["receivers"]
    body = {f"offense_{k}": OFFENSE[k] for k in range(5)}
    for i, name in enumerate(names):
        d, clear, marker, pressure = pass_features(o, i, L)
        rx, ry, _ = body[name]
        assert d == pytest.approx(math.hypot(rx, ry), abs=1e-4)
        assert marker == pytest.approx(min(math.hypot(rx - x, ry - y) for x, y, _ in DEFENSE), abs=1e-4)
        assert pressure == pytest.approx(math.hypot(1.0, 1.0), abs=1e-4)
        assert 0.0 <= clear <= d
    g, clear, ahead = shot_features(o, L)
    # on the way from (0, 0) to the goal (9, 0): (1, 1), (1.2, -1.1), (2.5, 0.4) are within 2 m; (-0.6, 1.5) is behind
    assert g == pytest.approx(9.0, abs=1e-4) and ahead == 3 and 0.0 <= clear < 1.0


def test_binarization_indexes_all_512_states_once():
    th = [0.5, 0.4, 0.6, 0.5, 0.15, 0.5, 0.3, 0.5, 0.7]
    b = Binarizer(th)
    assert b.n_states == 512
    seen = []
    for bits in itertools.product((0, 1), repeat=9):
        values = [t + (0.05 if bit else -0.05) for t, bit in zip(th, bits)]
        s = b(values)
        assert b.decode(s) == list(bits)
        seen.append(s)
    assert sorted(seen) == list(range(512))
    assert b([t for t in th]) == 511  # a value at its threshold is bit 1
    assert Binarizer(th[:5]).n_states == 32


def test_gate_smdp_q_update_on_a_hand_made_transition():
    g = Gate(4, 5, alpha=0.5, gamma=0.9)
    g.Q[2] = [1.0, 3.0, 0.0, -1.0, 2.0]
    # 2 s between decisions: target = 0.1 + 0.9**2 * max Q(s') = 0.1 + 0.81 * 3 = 2.53
    td = g.update(0, 1, 0.1, 2.0, 2, False)
    assert td == pytest.approx(2.53)
    assert g.Q[0, 1] == pytest.approx(1.265)
    # terminal: target = r
    g.update(0, 1, 10.0, 5.0, None, True)
    assert g.Q[0, 1] == pytest.approx(1.265 + 0.5 * (10.0 - 1.265))
    assert g.visits[0, 1] == 2
    assert g.act(2) == 1 and g.act(2, epsilon=1.0, rng=np.random.default_rng(0)) in range(5)


def test_visits_schedule_averages_the_targets_then_steps_alpha():
    g = Gate(2, 2, alpha=0.25, gamma=0.9, schedule="visits")
    g.Q[:] = 7.0                                  # the first update replaces the initial value
    for r, want in ((3.0, 3.0), (6.0, 4.5), (0.0, 3.0), (8.0, 4.25)):   # mean of the targets so far
        g.update(0, 1, r, 1.0, None, True)
        assert g.Q[0, 1] == pytest.approx(want)
    # the 5th update would step 1/5 < alpha: the step is alpha from here on
    g.update(0, 1, 0.25, 1.0, None, True)
    assert g.Q[0, 1] == pytest.approx(4.25 + 0.25 * (0.25 - 4.25)) and g.visits[0, 1] == 5
    # a non-terminal backup uses the same step: first update of (1, 0) takes its whole target
    g.update(1, 0, 0.5, 2.0, 0, False)
    assert g.Q[1, 0] == pytest.approx(0.5 + 0.81 * g.Q[0].max())
    back = Gate.from_snapshot(g.export())
    assert back.schedule == "visits" and back.step_size(5.0) == 0.25 and back.step_size(1.0) == 0.5
    old = g.export()
    del old["schedule"]                           # snapshots written before the schedule existed
    assert Gate.from_snapshot(old).schedule == "constant"
    with pytest.raises(ValueError, match="schedule"):
        Gate(2, 2, schedule="harmonic")


@pytest.mark.parametrize("schedule", ["constant", "visits"])
@pytest.mark.parametrize("seed", range(6))
def test_episode_circulation_equals_per_decision_updates_then_circulate(seed, schedule):
    """The sparse episode merge gives the dense path's tables bit for bit: players that decide
    several times, revisit an entry, back up through their own earlier update, share entries."""
    rng = np.random.default_rng(seed)
    n_states, players = 8, ["p0", "p1", "p2", "p3", "p4"]
    start = Gate(n_states, 5, alpha=0.3 if schedule == "constant" else 0.05, gamma=0.9, schedule=schedule)
    start.Q[:] = rng.normal(size=start.Q.shape)
    start.visits[:] = rng.integers(0, 5, size=start.visits.shape)
    for episode in range(20):
        base = start.export()
        n = int(rng.integers(1, 9))
        decisions = [(players[int(rng.integers(3))], int(rng.integers(n_states)), int(rng.integers(5)),
                      float(rng.normal()), float(rng.uniform(0.1, 3.0)), k == n - 1 and bool(rng.integers(2)))
                     for k in range(n)]
        dense = {p: Gate.from_snapshot(base) for p in players}
        for k, (p, s, a, r, tau, done) in enumerate(decisions):
            s2 = decisions[k + 1][1] if k + 1 < n else None
            dense[p].update(s, a, r, tau, s2, done or s2 is None)
        want = circulate(list(dense.values()), base)
        sparse = {p: Gate.from_snapshot(base) for p in players}
        got = circulate_episode(sparse, base, decisions)
        for name in ("Q", "visits"):
            assert got[name].tobytes() == want[name].tobytes()
            assert base[name].tobytes() == start.export()[name].tobytes()   # base left alone
        assert all(g.Q.tobytes() == want["Q"].tobytes() for g in sparse.values())
        start.load(got)


def test_circulation_makes_every_table_the_merged_one():
    rng = np.random.default_rng(1)
    gates = [Gate(32, 5, alpha=0.2) for _ in range(5)]
    base = gates[0].export()
    for g in gates:
        g.load(base)
    for k, g in enumerate(gates[:3]):  # players 3 and 4 did not decide in this episode
        for _ in range(4):
            g.update(int(rng.integers(32)), int(rng.integers(5)), float(rng.normal()), 1.0, int(rng.integers(32)), False)
    gates[0].update(7, 4, 10.0, 1.0, None, True)  # only player 0 touches (7, 4)
    expected = merge_deltas(base, [g.export() for g in gates])
    twins = [Gate.from_snapshot(g.export()) for g in gates]
    merged = circulate(gates, base)
    # naming the players that learned sums only their deltas: the same tables, bit for bit
    lean = circulate(twins, base, updated=[True, True, True, False, False])
    for name in ("Q", "visits"):
        assert merged[name].tobytes() == lean[name].tobytes()
    assert all(t.Q.tobytes() == merged["Q"].tobytes() for t in twins)
    with pytest.raises(ValueError, match="flags"):
        circulate(twins, base, updated=[True])
    np.testing.assert_array_equal(merged["Q"], expected["Q"])
    for g in gates:
        np.testing.assert_array_equal(g.Q, merged["Q"])
        np.testing.assert_array_equal(g.visits, merged["visits"])
    assert merged["Q"][7, 4] == pytest.approx(0.2 * 10.0)
    assert merged["visits"].sum() == 13
    assert mas.load  # snapshots are plain: mas.save accepts them
    Gate.from_snapshot(merged)
    # the team table is held once; a player's next update writes into its own copy only
    team_q = merged["Q"].copy()
    gates[1].update(3, 2, 5.0, 1.0, None, True)
    assert merged["Q"].tobytes() == team_q.tobytes()
    assert all(g.Q.tobytes() == team_q.tobytes() for k, g in enumerate(gates) if k != 1)
    assert gates[1].Q[3, 2] != team_q[3, 2] and gates[1].visits[3, 2] == merged["visits"][3, 2] + 1


def _run_main(argv, capsys):
    from trainers.cli import main

    try:
        main(argv)
        code = 0
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    from trainers.cli import main

    tmp = tmp_path_factory.mktemp("gate")
    sets = ["trials=30", "algo.pretrain.trials=40", f"algo.pretrain.cache={tmp / 'cache'}", "algo.image_every=15",
            "logging.tensorboard=true"]
    argv = ["train", str(ROOT / "configs" / "offense5on4.yaml"), "--run-dir", str(tmp / "run"), "--workers", "0"]
    for s in sets:
        argv += ["--set", s]
    main(argv)
    return tmp, sets


def test_short_training_run_end_to_end(short_run):
    tmp, sets = short_run
    run = tmp / "run"
    lines = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["trial"] for r in lines] == list(range(30))
    for r in lines:
        assert r["outcome"] in ("success", "failure", "draw") and isinstance(r["passes"], int)
        assert sum(r["actions"].values()) == r["steps"] and r["epsilon"] == 0.2
    tables = mas.load(run / "tables.mas")
    assert tables["gate"]["Q"].shape == (512, 5) and tables["gate"]["visits"].sum() == sum(r["steps"] for r in lines)
    assert mas.load(run / "modules.mas")["kind"] == "GateBehaviours"
    assert any(p.name.startswith("events.out.tfevents") for p in run.iterdir())
    # the modules were pretrained once and cached: a second pretrain finds them
    from trainers.pretrain import pretrain

    path = pretrain(str(ROOT / "configs" / "offense5on4.yaml"), [s for s in sets if "pretrain" in s])
    assert Path(path).parent == tmp / "cache" and len(list((tmp / "cache").glob("*.mas"))) == 1


def test_eval_prints_the_json_line(short_run, capsys):
    tmp, _ = short_run
    for eps in ("0", "1"):
        code, out, _ = _run_main(["eval", str(tmp / "run"), "--epsilon", eps, "--trials", "6"], capsys)
        assert code == 0
        last = json.loads(out.strip().splitlines()[-1])
        assert set(last) == {"success", "failure", "draw", "trials"} and last["trials"] == 6
        assert last["success"] + last["failure"] + last["draw"] == pytest.approx(1.0)



def test_eval_refuses_modules_of_another_feature_version(short_run, capsys, tmp_path):
    import shutil
    from trainers.algorithms.gate.behaviours import FEATURE_VERSION

    tmp, _ = short_run
    run = tmp_path / "run"
    shutil.copytree(tmp / "run", run)
    snap = mas.load(run / "modules.mas")
    snap["version"] = FEATURE_VERSION - 1   # pretrained with the older bins
    mas.save(snap, run / "modules.mas")
    before = (run / "modules.mas").read_bytes()
    code, out, err = _run_main(["eval", str(run), "--trials", "2"], capsys)
    assert code == 2 and str(run / "modules.mas") in err and "feature version" in err and "pretrain" in err
    assert (run / "modules.mas").read_bytes() == before

def test_configs_have_1500_trials_and_the_right_gate_sizes():
    from trainers.config import load_config

    for name, estimators in (("offense5on4.yaml", True), ("offense5on4_no_estimators.yaml", False)):
        config = load_config(ROOT / "configs" / name)
        assert config.algo.name == "gate" and config.algo.estimators is estimators and config.trials >= 1500
        assert config.algo.epsilon == 0.2

def test_reproduce_fig15_writes_results_tables_and_plots(short_run):
    from trainers.reproduce import reproduce

    tmp, sets = short_run
    out = tmp / "fig15"
    res = reproduce("fig15", out, seeds=1, workers=1, overrides=[s for s in sets if "image_every" not in s]
                    + ["trials=20", "logging.tensorboard=false"], eval_trials=4)
    assert set(res["configs"]) == {"estimators", "no_estimators"}
    for name in ("results.json", "fig15.md", "fig15_rates.png", "fig15_passes.png"):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text())
    assert len(data["configs"]["estimators"]["success_rate"][0]) == 20
    assert set(data["checks"]) >= {"success_by_1000_ge_25", "greedy_eval_ge_45", "random_eval_le_10",
                                   "no_estimators_5_points_lower", "passes_fall_in_second_half"}
    assert "≈21 %" in (out / "fig15.md").read_text()
    assert mas.load(out / "runs" / "no_estimators__seed0" / "tables.mas")["gate"]["Q"].shape == (32, 5)


def test_trial_log_keeps_the_window_totals_as_a_sum_over_the_window():
    """train/action_freq/* from running totals equal the plain sum over the last `window` trials, resumed too."""
    from trainers.algorithms.gate.behaviours import ACTIONS
    from trainers.algorithms.gate.config import TabularGateConfig as GateAlgoConfig
    from trainers.algorithms.gate.plugin import GateTrialLog

    class Scalars:
        def __init__(self):
            self.last = {}
            self.scalars_due = True

        def scalar(self, tag, value, step):
            self.last[tag] = value

    rng = np.random.default_rng(5)
    log, sink = GateTrialLog(GateAlgoConfig(window=7)), Scalars()
    records = [{"outcome": ["success", "failure", "draw"][int(rng.integers(3))],
                "actions": {n: int(rng.integers(4)) for n in ACTIONS}} for _ in range(30)]
    for k, rec in enumerate(records):
        sink.scalars_due = k % 3 != 1   # a trial without TensorBoard scalars still enters the window
        sink.last.clear()
        log.log(sink, k, rec, None)
        if not sink.scalars_due:
            assert sink.last == {}
            continue
        window = [[r["actions"][n] for n in ACTIONS] for r in records[max(0, k - 6):k + 1]]
        tot = np.sum(window, axis=0)
        for n, c in zip(ACTIONS, tot):
            assert sink.last[f"train/action_freq/{n}"] == c / max(1, tot.sum())
        assert sink.last["train/success_rate"] == [r["outcome"] for r in records[max(0, k - 6):k + 1]].count(
            "success") / len(window)
        if k == 12:   # a resumed log continues exactly
            resumed = GateTrialLog(GateAlgoConfig(window=7))
            resumed.restore(log.state())
            log = resumed
