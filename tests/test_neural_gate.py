"""The neural gate's learner (torchrl DQN): its updates, the semi-Markov discount, circulation among the
attackers, snapshots (published, exported, corrupt or mismatched)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

pytest.importorskip("torchrl")

import mas  # noqa: E402
from trainers.algorithms.gate.config import NeuralGateConfig  # noqa: E402
from trainers.algorithms.gate.learner import Decision, Features, GateSpec  # noqa: E402
from trainers.algorithms.gate.neural import NeuralGate  # noqa: E402

from tests.test_distributed import same  # noqa: E402

AGENTS = tuple(f"offense_{i}" for i in range(5))
SPEC = GateSpec(agents=AGENTS, n_values=9, n_states=512, n_actions=5, obs_size=36, seed=3)


def config(**kw) -> NeuralGateConfig:
    replay = {"capacity": 500, "batch_size": 8, "warmup": 8, **kw.pop("replay", {})}
    return NeuralGateConfig(**{"hidden": [16], "replay": replay, **kw})


def episode(rng, n: int = 4, agents=AGENTS, tau: float = 0.5) -> list[Decision]:
    out = []
    for k in range(n):
        values = tuple(float(v) for v in rng.random(9))
        feats = Features(values, 0, rng.standard_normal(36).astype(np.float32))
        out.append(Decision(agents[k % len(agents)], feats, int(rng.integers(5)), float(k == n - 1) * 10.0, tau,
                            k == n - 1))
    return out


def params(module) -> dict:
    return {k: v.detach().numpy().copy() for k, v in module.state_dict().items()}


def test_a_few_dqn_updates_lower_the_loss_on_a_fixed_batch():
    learner = NeuralGate(config(lr=0.01), SPEC)
    batch = learner.transitions(episode(np.random.default_rng(0), n=16))
    loss = lambda: float(learner.loss(batch.clone())["loss"].detach())  # noqa: E731
    first = loss()
    for _ in range(50):
        learner.update(batch.clone())
    assert loss() < 0.5 * first


@pytest.mark.parametrize("double_dqn", [True, False])
def test_a_decision_of_tau_seconds_is_discounted_by_gamma_to_the_tau(double_dqn):
    """DQNLoss's target of a non-terminal transition with reward 0: gamma ** tau times the target
    network's value of the next state's action (the online network's greedy one, in double DQN)."""
    import torch

    gamma = 0.9
    learner = NeuralGate(config(gamma=gamma, double_dqn=double_dqn), SPEC)
    rng = np.random.default_rng(1)
    decisions = [d._replace(reward=0.0, done=False, tau=tau) for d, tau in zip(episode(rng, n=3), (2.0, 0.5, 1.0))]
    td = learner.transitions(decisions)[:2]   # two non-terminal transitions, tau 2 s and 0.5 s
    with torch.no_grad():
        nxt = learner.net(td["next"].clone())
        q_next = learner.net(td["next"].clone())["action_value"]   # target == online at the start
        target = learner.loss.value_estimator.value_estimate(
            td.clone(), target_params=learner.loss.target_value_network_params,
            next_value=q_next.gather(-1, nxt["action"].unsqueeze(-1)) if double_dqn else None).squeeze(-1)
    best = q_next.gather(-1, nxt["action"].unsqueeze(-1)).squeeze(-1)
    assert torch.allclose(target, torch.tensor([gamma ** 2.0, gamma ** 0.5]) * best, atol=1e-6)
    assert not torch.allclose(target, gamma * best)   # not the per-step gamma of a plain MDP


def test_after_an_episode_every_teammate_holds_the_teams_network_built_from_all_passers():
    learner = NeuralGate(config(), SPEC)
    before = params(learner.copies[AGENTS[0]])
    rng = np.random.default_rng(2)
    stats = [learner.learn_episode(episode(rng, n=5)) for _ in range(3)]
    assert stats[-1]["replay_size"] == 15 and "loss" in stats[-1] and "q_mean" in stats[-1]
    team = params(learner.net)
    assert not same(team, before)
    for agent in AGENTS:   # each its own module, all equal to the team's network
        assert learner.copies[agent] is not learner.copies[AGENTS[0]] or agent == AGENTS[0]
        assert same(params(learner.copies[agent]), team)


def test_acting_depends_only_on_the_trials_rng_and_epsilon():
    learner = NeuralGate(config(), SPEC)
    feats = episode(np.random.default_rng(3), n=1)[0].features
    draws = lambda seed, eps: [learner.act(AGENTS[k % 5], feats, eps, r)  # noqa: E731
                               for r in [np.random.default_rng(seed)] for k in range(40)]
    assert draws(7, 0.5) == draws(7, 0.5) and draws(7, 0.5) != draws(8, 0.5)
    assert len(set(draws(7, 0.0))) == 1 and len(set(draws(7, 1.0))) > 1


def test_exported_learner_loads_into_a_fresh_one_and_goes_on_identically():
    rng = np.random.default_rng(4)
    episodes = [episode(rng, n=int(rng.integers(1, 6))) for _ in range(8)]
    a = NeuralGate(config(target="hard", target_interval=3), SPEC)
    for ep in episodes[:4]:
        a.learn_episode(ep)
    snap = pickle.loads(pickle.dumps(a.export()))
    mas.persist._check_plain(snap)   # what mas.save accepts: containers, numbers, numpy arrays
    b = NeuralGate(config(target="hard", target_interval=3), SPEC)
    b.load(snap)
    assert same(b.export(), a.export())
    for ep in episodes[4:]:
        assert a.learn_episode(ep) == b.learn_episode(ep)
    assert same(a.export(), b.export())


def test_published_version_is_the_online_network_alone():
    a = NeuralGate(config(), SPEC)
    a.learn_episode(episode(np.random.default_rng(5), n=12))
    pub = a.publish()
    assert "learner" not in pub and len(pickle.dumps(pub)) < len(pickle.dumps(a.export())) / 2
    b = NeuralGate(config(), GateSpec(**{**SPEC.__dict__, "seed": 9}))   # other initial weights
    b.load(pub)
    assert same(params(b.copies[AGENTS[2]]), params(a.net))


@pytest.mark.parametrize("change, named", [({"input": "obs"}, "n_in"), ({"hidden": [8]}, "hidden")])
def test_a_network_of_another_shape_is_refused(change, named):
    snap = NeuralGate(config(), SPEC).export()
    with pytest.raises(ValueError, match=named):
        NeuralGate(config(**change), SPEC).load(snap)
    with pytest.raises(ValueError, match="not a neural gate"):
        NeuralGate(config(), SPEC).load({"kind": "GateTable", "Q": np.zeros((512, 5))})
