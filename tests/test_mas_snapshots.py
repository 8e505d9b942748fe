"""export / from_snapshot / merge of every learned object, and the versioned atomic file format."""
import hashlib
import os
import pickle

import numpy as np
import pytest

from mas import CorruptSnapshotError, ForwardModel, LearningModule, ModularAgent, Planner, load, save
from mas.persist import MAGIC
from mas.synthetic import TabularMDP

S, A = 20, 3


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(11)
    mdp = TabularMDP.random(S, A, k=3, rng=rng, p_done=0.05)
    return mdp.transitions(2000, rng)


def trained(cls, transitions, **kw):
    obj = cls(S, A, **kw)
    for t in transitions:
        if isinstance(obj, ForwardModel):
            obj.update(*t)
        elif isinstance(obj, LearningModule):
            obj.observe(t)
        else:
            obj.observe(*t)
    return obj


def assert_models_equal(m1, m2):
    e1, e2 = m1.export(), m2.export()
    for key in ("next_sa", "next_s2", "next_count", "n"):
        np.testing.assert_array_equal(e1[key], e2[key])
    for key in ("r_sum", "tau_sum"):
        np.testing.assert_allclose(e1[key], e2[key], rtol=1e-12)
    assert m1.total == m2.total


def test_forward_model_merge_of_halves_equals_all(data):
    whole = trained(ForwardModel, data)
    half = trained(ForwardModel, data[:1000])
    half.merge(trained(ForwardModel, data[1000:]).export())
    assert_models_equal(half, whole)
    assert half.predecessors(5) == whole.predecessors(5)
    t = data[7]
    assert half.prob(t.s, t.a, t.s2, t.done) == pytest.approx(whole.prob(t.s, t.a, t.s2, t.done))
    assert_models_equal(ForwardModel.from_snapshot(whole.export()), whole)
    with pytest.raises(ValueError):
        half.merge(ForwardModel(S + 1, A).export())


def test_module_merge_replans_to_the_merged_model(data):
    whole = trained(LearningModule, data, gamma=0.9)
    whole.replan(full=True)
    half = trained(LearningModule, data[:1000], gamma=0.9)
    half.merge(trained(LearningModule, data[1000:], gamma=0.9).export())
    assert_models_equal(half.model, whole.model)
    np.testing.assert_allclose(half.planner.Q, whole.planner.Q, atol=1e-7)
    assert np.abs(whole.planner.Q).max() > 0.5


def test_small_delta_merge_replans_incrementally(data):
    base = trained(LearningModule, data[:1997], gamma=0.9, theta=1e-11)
    iterations_before = base.planner.backups
    base.merge(trained(LearningModule, data[1997:], gamma=0.9).export())   # touches <= 3 of 60 (s,a)
    assert base.planner.backups > iterations_before        # swept, not solved by value iteration
    exact = Planner(base.model, gamma=0.9, theta=1e-11)
    np.testing.assert_allclose(base.planner.Q, exact.Q, atol=1e-8)


def test_planner_snapshot_round_trip_keeps_sweeping(data):
    module = trained(LearningModule, data[:500], n_backups=3, theta=1e-9)
    clone = LearningModule.from_snapshot(module.export())
    np.testing.assert_array_equal(clone.planner.Q, module.planner.Q)
    for t in data[500:900]:
        module.observe(t)
        clone.observe(t)
    module.replan()
    clone.replan()
    np.testing.assert_allclose(clone.planner.Q, module.planner.Q, atol=1e-7)
    with pytest.raises(ValueError):
        Planner.from_snapshot(module.planner.export(), ForwardModel(S + 1, A))


def test_agent_snapshot_resumes_identically():
    rng = np.random.default_rng(5)
    left, right = TabularMDP.ring(8, 2, +1), TabularMDP.ring(8, 2, -1)
    agent = ModularAgent(8, 2, max_modules=2, window=10, patience=10, min_experience=100)
    for t in left.transitions(800, rng) + right.transitions(300, rng):
        agent.observe(*t)
    assert agent.n_modules == 2
    clone = ModularAgent.from_snapshot(pickle.loads(pickle.dumps(agent.export())))
    future = left.transitions(200, rng)
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    for t in future:
        assert agent.observe(*t) == clone.observe(*t)
        assert agent.act(t.s2, 0.2, r1) == clone.act(t.s2, 0.2, r2)
    assert agent.reliabilities() == pytest.approx(clone.reliabilities())
    np.testing.assert_allclose(agent.modules[1].planner.Q, clone.modules[1].planner.Q)


def test_agent_snapshot_round_trip_is_exact_and_keeps_learning_exactly():
    """``from_snapshot(export())`` restores every table bit for bit, the sweep queue, argmax table and
    entry order included (so a checkpoint does not perturb a run), and the copy then learns, plans and
    acts exactly as the original; a snapshot without the sweep state (older files) still loads."""
    rng = np.random.default_rng(12)
    left, right = TabularMDP.ring(40, 6, +1), TabularMDP.ring(40, 6, -1)
    agent = ModularAgent(40, 6, max_modules=2, window=10, patience=10, min_experience=100, n_backups=2)
    for t in left.transitions(800, rng) + right.transitions(300, rng):
        agent.observe(*t)
    assert agent.n_modules == 2 and all(m.planner.pending() > 0 for m in agent.modules)
    clone = ModularAgent.from_snapshot(pickle.loads(pickle.dumps(agent.export())))

    def tables(a):   # the planner's integer table but for its scratch (touched-state list, running count)
        out = [m.planner.backups for m in a.modules]
        for m in a.modules:
            model, planner, S = m.model, m.planner, m.n_states
            out += [x.tobytes() for x in (model._stats, model._heads, model._ent[:model._n_ent],
                                          model._cnt[:model._n_ent], planner._F, planner._I[:2 * S + 1],
                                          planner._I[3 * S + 2:3 * S + 3], planner._heap[:planner.pending()])]
        return out

    assert tables(clone) == tables(agent)
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    for t in left.transitions(300, rng) + right.transitions(100, rng):
        assert agent.observe(*t) == clone.observe(*t)
        assert agent.act(t.s2, 0.2, r1) == clone.act(t.s2, 0.2, r2)
    assert agent.replan(50) == clone.replan(50) and tables(clone) == tables(agent)
    old = agent.export()
    for m in old["modules"]:
        for key in ("coef", "best", "queued", "queue", "backups"):
            del m["planner"][key]
    rebuilt = ModularAgent.from_snapshot(old)
    np.testing.assert_array_equal(rebuilt.modules[1].planner.Q, agent.modules[1].planner.Q)
    bad = agent.export()
    bad["modules"][0]["planner"]["queue"][0, 1] = 41.0      # a state past the terminal
    with pytest.raises(ValueError, match="queue or best"):
        ModularAgent.from_snapshot(bad)


def test_monolithic_agent_merge_of_halves_equals_all(data):
    whole = trained(ModularAgent, data)
    half = trained(ModularAgent, data[:1000])
    half.merge(trained(ModularAgent, data[1000:]).export())
    assert half.n_modules == 1
    assert_models_equal(half.modules[0].model, whole.modules[0].model)
    whole.modules[0].replan(full=True)
    np.testing.assert_allclose(half.modules[0].planner.Q, whole.modules[0].planner.Q, atol=1e-7)


def _internals(agent: ModularAgent) -> list[np.ndarray]:
    out = []
    for m in agent.modules:
        model, planner = m.model, m.planner
        out += [model._stats, model._heads, model._ent[:model._n_ent], model._cnt[:model._n_ent], planner._F,
                planner._I, planner._heap[:int(planner._ctl[0])]]
    return out


def test_pickled_live_agent_is_compact_bit_identical_and_keeps_learning_identically():
    """A pickle of the live learner (what distributed training ships) stores the mostly-empty tables
    sparsely and restores every internal array bit for bit, -0.0 included; the copy then learns and plans
    exactly as the original."""
    from mas._pickling import Sparse, pack

    rng = np.random.default_rng(5)
    left, right = TabularMDP.ring(8, 2, +1), TabularMDP.ring(8, 2, -1)
    agent = ModularAgent(40, 6, max_modules=2, window=10, patience=10, min_experience=100)
    for t in left.transitions(800, rng) + right.transitions(300, rng):
        agent.observe(*t)
    agent.modules[0].planner._F[-1] = -0.0           # an entry equal to the fill value but for its sign bit
    blob = pickle.dumps(agent, protocol=5)
    assert len(blob) < 0.5 * len(pickle.dumps([a.copy() for a in _internals(agent)], protocol=5))
    clone = pickle.loads(blob)
    for a, b in zip(_internals(agent), _internals(clone)):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes() and b.flags.writeable
    assert np.signbit(clone.modules[0].planner._F[-1])
    assert len(clone.modules[0].planner._heap) == len(agent.modules[0].planner._heap)
    for t in left.transitions(300, rng):
        assert agent.observe(*t) == clone.observe(*t)
    for a, b in zip(_internals(agent), _internals(clone)):
        assert a.tobytes() == b.tobytes()
    dense = np.arange(10.0)
    assert pack(dense, 0.0) is dense and isinstance(pack(np.zeros(100), 0.0), Sparse)


def test_unpickling_into_lent_memory_is_bit_identical_and_takes_that_memory():
    """``mas._pickling.reusing`` (a worker loading a new version into its old tables' memory): the copy is
    bit for bit the plain unpickled one, whatever the lent arrays held (the whole heap too), it occupies
    the lent arrays, and it learns as the plain copy does; views, read-only arrays and anything unpickled
    outside the block get no lent memory."""
    from mas._pickling import empty, reusing

    rng = np.random.default_rng(6)
    left, right = TabularMDP.ring(8, 2, +1), TabularMDP.ring(8, 2, -1)
    agent = ModularAgent(40, 6, max_modules=2, window=10, patience=10, min_experience=100)
    for t in left.transitions(800, rng) + right.transitions(300, rng):
        agent.observe(*t)
    blob = pickle.dumps(agent, protocol=5)
    plain, old = pickle.loads(blob), pickle.loads(blob)
    lent = old.buffers()
    assert len(lent) == 4 * agent.n_modules
    for b in lent:
        b.fill(7)                                        # what a worker's copy held: anything
    with reusing(lent):
        clone = pickle.loads(blob)
    full_heaps = [m.planner._heap for m in plain.modules], [m.planner._heap for m in clone.modules]
    for a, b in zip(_internals(plain) + full_heaps[0], _internals(clone) + full_heaps[1]):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes() and b.flags.writeable
    assert all(any(b is x for x in lent) for b in clone.buffers())
    assert not any(empty(b.shape, b.dtype) is b for b in lent)   # the block is over: fresh memory again
    for t in left.transitions(300, rng):
        assert plain.observe(*t) == clone.observe(*t)
    for a, b in zip(_internals(plain), _internals(clone)):
        assert a.tobytes() == b.tobytes()
    frozen, view = np.zeros(5), np.zeros((2, 5))[0]
    frozen.flags.writeable = False
    with reusing([frozen, view, np.zeros(5)[::1]]):
        got = [empty((5,)) for _ in range(3)]
    assert not any(g is frozen or g is view for g in got) and sum(g.base is None for g in got) == 3


def test_agent_merge_pairs_modules_by_likelihood():
    rng = np.random.default_rng(8)
    left, right = TabularMDP.ring(8, 2, +1), TabularMDP.ring(8, 2, -1)
    kw = dict(max_modules=2, window=10, patience=10, min_experience=100)
    x, y = ModularAgent(8, 2, **kw), ModularAgent(8, 2, **kw)
    for t in left.transitions(600, rng) + right.transitions(600, rng):
        x.observe(*t)                                   # x: LM0 = left, LM1 = right
    for t in right.transitions(600, rng) + left.transitions(600, rng):
        y.observe(*t)                                   # y: LM0 = right, LM1 = left
    assert x.n_modules == y.n_modules == 2
    before = [m.model.export()["n"].copy() for m in x.modules]
    snap = y.export()
    x.merge(snap, match="likelihood")
    np.testing.assert_array_equal(x.modules[0].model.n, before[0] + snap["modules"][1]["model"]["n"])
    np.testing.assert_array_equal(x.modules[1].model.n, before[1] + snap["modules"][0]["model"]["n"])
    lone = ModularAgent(8, 2, **kw)                      # room left: an unexplained module is added
    for t in left.transitions(300, rng):
        lone.observe(*t)
    lone.merge(ModularAgent.from_snapshot(snap).export(), match="likelihood")
    assert lone.n_modules == 2


def test_save_load_round_trip(tmp_path, data):
    agent = trained(ModularAgent, data[:300])
    path = tmp_path / "agent.mas"
    save(agent.export(), path)
    back = load(path)
    clone = ModularAgent.from_snapshot(back)
    np.testing.assert_array_equal(clone.modules[0].planner.Q, agent.modules[0].planner.Q)
    assert back["config"] == agent.export()["config"]
    assert os.listdir(tmp_path) == ["agent.mas"]          # no temporary file left behind


def _write(path, body: bytes, digest: bytes | None = None):
    path.write_bytes(MAGIC + (digest or hashlib.sha256(body).digest()) + body)


@pytest.mark.parametrize("damage", ["truncate", "flip", "magic", "version", "format", "code", "empty"])
def test_corrupt_files_are_refused_naming_the_file(tmp_path, damage):
    good = tmp_path / "good.mas"
    save(ForwardModel(40, 4).export(), good)              # arrays of zeros make up most of the file
    raw = good.read_bytes()
    mid = len(raw) // 2                                   # inside an array: pickle alone would not notice
    bad = tmp_path / "bad.mas"
    if damage == "truncate":
        bad.write_bytes(raw[:-25])
    elif damage == "flip":
        bad.write_bytes(raw[:mid] + bytes([raw[mid] ^ 0x01]) + raw[mid + 1:])
    elif damage == "magic":
        bad.write_bytes(b"NOTMAS!!" + raw[8:])
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage in ("version", "format"):
        doc = {"format": "mas-table", "version": 1, "payload": {}}
        doc["version" if damage == "version" else "format"] = 2 if damage == "version" else "other"
        _write(bad, pickle.dumps(doc, protocol=4))
    else:                                                 # a pickle that would run code
        _write(bad, b"cos\nsystem\n(S'touch pwned'\ntR.")   # os.system("touch pwned")
    with pytest.raises(CorruptSnapshotError, match="bad.mas"):
        load(bad)
    assert good.read_bytes() == raw
    assert isinstance(load(good), dict)
    assert not (tmp_path / "pwned").exists() and not os.path.exists("pwned")


def test_failed_save_leaves_the_good_file_untouched(tmp_path):
    good = tmp_path / "table.mas"
    save(ForwardModel(4, 2).export(), good)
    raw = good.read_bytes()
    with pytest.raises(TypeError):
        save({"kind": "x", "bad": object()}, good)      # not a plain snapshot
    with pytest.raises(TypeError):
        save({"kind": "x", "arr": np.array([object()])}, good)
    assert good.read_bytes() == raw
    assert os.listdir(tmp_path) == ["table.mas"]
    assert issubclass(CorruptSnapshotError, ValueError)
