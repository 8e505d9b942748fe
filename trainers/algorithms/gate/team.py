"""The five attackers and their play loop: features at each decision, the gate learner's choice, the episode.

The lower layer (the behaviour modules) is fixed during gate learning, so the five players' identical
copies of it are held once. At each decision the passer's :class:`~.learner.Features` are computed
here, whatever the learner, and the learner picks the behaviour; after the episode it learns the
episode's decisions (and circulates them among the teammates).
"""

from __future__ import annotations

from mas.estimation import ObsLayout
from mas.gate import Binarizer
from trainers.algorithms.gate.behaviours import ACTIONS, Behaviours
from trainers.algorithms.gate.config import GateConfig
from trainers.algorithms.gate.learner import Decision, Features, GateLearner, GateSpec, LearnerFactory
from trainers.images import EpisodeFrames


class GateTeam:
    """Five attackers, each with its copy of the learner; the lower layer is shared (fixed)."""

    def __init__(self, algo: GateConfig, behaviours: Behaviours, agents: list[str], factory: LearnerFactory,
                 seed: int = 0):
        t = algo.thresholds
        n_recv = 4 if algo.estimators else 0
        self.algo = algo
        self.behaviours = behaviours
        self.binarizer = Binarizer([t.pass_value] * 4 + [t.shot_value] + [t.receive_value] * n_recv)
        self.agents = list(agents)
        self.spec = GateSpec(agents=tuple(self.agents), n_values=5 + n_recv, n_states=self.binarizer.n_states,
                             n_actions=len(ACTIONS), obs_size=behaviours.layout.size, seed=seed)
        self.learner: GateLearner = factory(algo, self.spec)

    def features(self, obs) -> Features:
        values = self.behaviours.values(obs, self.algo.estimators)
        return Features(tuple(values), self.binarizer(values), obs)   # the env's observations are fresh arrays


def make_team(algo: GateConfig, env, snapshot: dict, factory: LearnerFactory, seed: int = 0) -> GateTeam:
    """The five attackers of ``env`` with ``factory``'s learner over the behaviour modules ``snapshot``
    (``seed``: the run's, which the learner's own streams derive from)."""
    agents = [a for a in env.possible_agents if a.startswith("offense_")]
    return GateTeam(algo, Behaviours(snapshot, ObsLayout(env.observation_names(agents[0]))), agents, factory, seed)


def play(env, team: GateTeam, seed: int, rng, epsilon: float, learn: bool, frames: EpisodeFrames | None = None,
         decisions_out: list | None = None, trial: int | None = None) -> dict:
    """One episode; returns its record (without ``trial``). ``decisions_out`` (if given) is extended with
    the episode's :class:`~.learner.Decision` s, what ``GateLearner.learn_episode`` takes; ``frames`` (if
    given) takes its top views. ``trial`` sets the env's trial counter (its ``infos`` and the image
    caption; the play is the same)."""
    dt = env.world.params.frame_dt
    obs, infos = env.reset(seed=seed, options=None if trial is None else {"trial": trial})
    if frames is not None:
        frames.start()
    learner = team.learner
    decisions, counts, n_frames = [], [0] * len(ACTIONS), 0
    info = {}
    while env.agents:
        p = next(a for a in env.agents if infos[a]["passer"])
        features = team.features(obs[p])
        a = learner.act(p, features, epsilon, rng)
        if frames is not None:
            frames.label(f"{p}: {ACTIONS[a]}")
        obs, rewards, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
        info = infos[p]
        counts[a] += 1
        n_frames += info["frames"]
        decisions.append(Decision(p, features, a, float(rewards[p]), info["frames"] * dt, "outcome" in info))
    if frames is not None:
        frames.stop()
    if decisions_out is not None:
        decisions_out.extend(decisions)
    if learn:
        learner.learn_episode(decisions)
    return {"outcome": info["outcome"], "passes": int(info["passes"]), "frames": n_frames, "steps": len(decisions),
            "actions": dict(zip(ACTIONS, counts))}
