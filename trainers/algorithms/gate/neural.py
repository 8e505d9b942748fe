"""The neural gate: a DQN of torchrl's parts over the gate's 9 state values or the passer's raw observation.

Parts, as torchrl's own DQN examples put them together: an ``MLP`` inside a ``QValueActor``
(categorical actions: the five behaviours), an ``EGreedyModule`` for exploration, ``DQNLoss`` (double
DQN) with a ``SoftUpdate`` or ``HardUpdate`` target network, Adam, and a ``TensorDictReplayBuffer`` on
a ``LazyTensorStorage`` (uniform, or torchrl's ``PrioritizedSampler``).

Semi-Markov decisions, as the tabular gate's: a decision that lasted ``tau`` s is discounted by
``gamma ** tau``. torchrl's value estimators take a per-sample exponent of gamma from the
``steps_to_next_obs`` key (what its ``MultiStep`` transform writes for n-step returns); each stored
transition carries ``tau`` there, so ``DQNLoss``'s TD(0) target is ``r + gamma ** tau * Q'(s', a*)``.

Circulation: every attacker acts with its own copy of the network (on the CPU). After an episode, the
episode's transitions, all passers' alike, go into the team's one replay buffer and the team's network
learns from it; then every teammate's copy becomes that network. A shared replay rather than averaged
weight deltas: a passer decides one to three times an episode, too few transitions for an update of its
own, and the average of nonlinear networks' separate updates is not the network one update on all the
experience would give; the shared replay gives exactly that one learner's updates.

Determinism: one torch thread. Initial weights from a torch stream seeded by ``(seed, INIT)``; the
replay's sampling in the k-th learned episode from a generator seeded by ``(seed, k)`` (the master
learns trials in trial order, so k is the trial); exploration at a decision from a torch stream seeded
by a draw from the trial's ``rng``. So who plays or learns a trial does not matter.

Snapshots: :meth:`NeuralGate.export` holds everything a resumed run needs (the online and target
networks, Adam's state, the target updater's counter, the replay buffer with its write cursor, the
episode count); :meth:`NeuralGate.publish` only the online network (what players act with), and
:meth:`NeuralGate.load` takes either. Tensors travel as numpy arrays (:mod:`.neural_state`).
"""

from __future__ import annotations

import logging
from typing import Sequence

import numpy as np

from trainers.algorithms.gate.learner import Decision, Features, GateSpec
from trainers.algorithms.gate.neural_state import from_plain, to_plain
from trainers.errors import ConfigError

KIND = "NeuralGate"
INIT = 0x1417      # stream of the initial weights
LEARN = 0x4C52     # stream of the replay's sampling


def _stream(*key: int) -> int:
    return int(np.random.SeedSequence(list(key)).generate_state(1, np.uint64)[0] >> 1)


def resolve_device(device: str, strict: bool = True) -> str:
    """``auto``: cuda where torch sees a GPU, else cpu. ``cuda`` without one: a ``ConfigError`` if
    ``strict`` (the driver's check, before the run), else cpu (a Ray worker sees no GPU; it acts on cpu
    copies anyway, and a run trained on cuda evaluates on a machine without one)."""
    import torch

    if device == "auto" or (device == "cuda" and not strict):
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("algo.device: cuda, but torch sees no CUDA device here (use auto or cpu)")
    return device


def prioritized_sampler_error() -> str | None:
    """Why torchrl's ``PrioritizedSampler`` cannot be made here (its C++ segment trees), or None."""
    try:
        from torchrl.data import PrioritizedSampler

        PrioritizedSampler(2, alpha=0.6, beta=0.4)
    except (RuntimeError, ImportError) as err:
        return str(err).splitlines()[0]
    return None


class NeuralGate:
    """:class:`~trainers.algorithms.gate.learner.GateLearner` of a torchrl DQN (module docstring)."""

    @staticmethod
    def check(config) -> None:
        """Refuse, before a run folder is made, what this machine cannot run (one ``ConfigError`` line)."""
        try:
            import tensordict  # noqa: F401
            import torchrl  # noqa: F401
        except ImportError as err:
            raise ConfigError(f"algo.name {config.algo.name}: needs torchrl and tensordict ({err}); "
                              "install them with: pip install -e '.[neural]'") from None
        resolve_device(config.algo.device)
        if config.algo.replay.prioritized and (why := prioritized_sampler_error()) is not None:
            raise ConfigError(f"algo.replay.prioritized: torchrl's PrioritizedSampler is unavailable here ({why}); "
                              "set it false")

    def __init__(self, algo, spec: GateSpec):
        import torch
        from tensordict import TensorDict
        from torchrl.data import Categorical, LazyTensorStorage, PrioritizedSampler, TensorDictReplayBuffer
        from torchrl.modules import EGreedyModule
        from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate

        torch.set_num_threads(1)   # deterministic, and one core per Ray worker
        logging.getLogger("torchrl").setLevel(logging.WARNING)   # not a line per storage it makes
        self.torch, self.TensorDict = torch, TensorDict
        self.algo, self.spec, self.seed = algo, spec, spec.seed
        self.n_in = spec.n_values if algo.input == "values" else spec.obs_size
        self.device = resolve_device(algo.device, strict=False)
        self.shape = {"input": algo.input, "n_in": self.n_in, "n_actions": spec.n_actions,
                      "hidden": list(algo.hidden)}
        with torch.random.fork_rng(devices=[]):   # the process's own torch stream is left as it was
            torch.manual_seed(_stream(self.seed, INIT))
            self.net = self._actor(self.device)   # the team's network, which learns
            self.copies = {a: self._actor("cpu") for a in spec.agents}   # each attacker acts with its own
        self.loss = DQNLoss(self.net, loss_function=algo.loss, delay_value=True, double_dqn=algo.double_dqn,
                            action_space="categorical")
        self.loss.make_value_estimator(gamma=algo.gamma)
        self.updater = (SoftUpdate(self.loss, eps=algo.target_eps) if algo.target == "soft"
                        else HardUpdate(self.loss, value_network_update_interval=algo.target_interval))
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=algo.lr)
        rp = algo.replay
        self.generator = torch.Generator()
        sampler = PrioritizedSampler(rp.capacity, alpha=rp.alpha, beta=rp.beta) if rp.prioritized else None
        self.replay = TensorDictReplayBuffer(storage=LazyTensorStorage(rp.capacity, device=self.device),
                                             batch_size=rp.batch_size, generator=self.generator,
                                             **({"sampler": sampler} if sampler is not None else {}))
        self.explore = EGreedyModule(spec=Categorical(spec.n_actions), eps_init=algo.epsilon,
                                     eps_end=algo.epsilon, annealing_num_steps=1)
        self.episodes = 0
        self._circulate()

    def _actor(self, device):
        from torchrl.data import Categorical
        from torchrl.modules import MLP, QValueActor

        mlp = MLP(in_features=self.n_in, out_features=self.spec.n_actions, num_cells=list(self.algo.hidden),
                  activation_class=self.torch.nn.ReLU, device=device)
        return QValueActor(module=mlp, in_keys=["observation"], spec=Categorical(self.spec.n_actions),
                           action_space="categorical")

    def _input(self, features: Features) -> np.ndarray:
        return np.asarray(features.values if self.algo.input == "values" else features.obs, dtype=np.float32)

    # ------------------------------------------------------------------------------------- acting
    def act(self, agent: str, features: Features, epsilon: float, rng) -> int:
        torch = self.torch
        td = self.TensorDict({"observation": torch.from_numpy(self._input(features)).unsqueeze(0)}, batch_size=[1])
        with torch.no_grad(), torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(rng.integers(2 ** 63)))
            self.explore.eps.fill_(epsilon)
            td = self.explore(self.copies[agent](td))
        return int(td["action"][0])

    # ----------------------------------------------------------------------------------- learning
    def transitions(self, decisions: Sequence[Decision]):
        """The episode's transitions as a TensorDict: the successor of a decision is the next one (the
        next passer's); ``steps_to_next_obs`` is the decision's ``tau`` (the discount's exponent)."""
        torch = self.torch
        x = np.stack([self._input(d.features) for d in decisions])
        done = np.array([d.done for d in decisions], dtype=bool)
        done[-1] = True
        t = lambda a, dtype=torch.float32: torch.as_tensor(a, dtype=dtype).unsqueeze(-1)  # noqa: E731
        return self.TensorDict({
            "observation": torch.from_numpy(x),
            "action": torch.tensor([d.action for d in decisions], dtype=torch.long),
            "steps_to_next_obs": t([d.tau for d in decisions]),
            "next": {"observation": torch.from_numpy(np.concatenate([x[1:], x[-1:]])),
                     "reward": t([d.reward for d in decisions]),
                     "done": t(done, torch.bool), "terminated": t(done, torch.bool)},
        }, batch_size=[len(decisions)], device=self.device)

    def update(self, sample) -> float:
        """One DQN step on ``sample``: loss, backward, Adam, target update (and priorities)."""
        loss = self.loss(sample)["loss"]
        self.optim.zero_grad()
        loss.backward()
        self.optim.step()
        self.updater.step()
        if self.algo.replay.prioritized:
            self.replay.update_tensordict_priority(sample)
        return float(loss.detach())

    def learn_episode(self, decisions: Sequence[Decision]) -> dict:
        """Store the episode's transitions in the team's replay, learn (``update_every``), circulate.
        Returns the learner's scalars: ``replay_size`` and, once it learns, ``loss`` (the mean over the
        episode's updates) and ``q_mean`` (the greedy Q, mean over the last update's batch)."""
        algo = self.algo
        if decisions:
            self.replay.extend(self.transitions(decisions))
        self.generator.manual_seed(_stream(self.seed, LEARN, self.episodes))
        self.episodes += 1
        stats: dict = {"replay_size": len(self.replay)}
        if len(self.replay) >= max(algo.replay.warmup, algo.replay.batch_size):
            steps = algo.updates_per_step * (len(decisions) if algo.update_every == "decision" else 1)
            losses = []
            for _ in range(steps):
                sample = self.replay.sample()
                losses.append(self.update(sample))
            if losses:
                with self.torch.no_grad():
                    stats["loss"] = float(np.mean(losses))
                    stats["q_mean"] = float(self.net(sample)["chosen_action_value"].mean())
        self._circulate()
        return stats

    def _circulate(self) -> None:
        state = self.net.state_dict()
        for copy in self.copies.values():
            copy.load_state_dict(state)

    # ---------------------------------------------------------------------------------- snapshots
    def publish(self) -> dict:
        """The online network (numpy), what a player acting on this version needs."""
        return {"kind": KIND, **self.shape, "net": to_plain(self.net.state_dict()), "episodes": self.episodes}

    def export(self) -> dict:
        """Everything a resumed run needs: :meth:`publish` plus the target network (inside the loss's
        state), Adam's state, the target updater's counter and the replay buffer."""
        return {**self.publish(), "learner": {
            "loss": to_plain(self.loss.state_dict()), "optim": to_plain(self.optim.state_dict()),
            "updater": to_plain(self.updater.state_dict()), "replay": self._replay_state()}}

    def _replay_state(self) -> dict:
        """The replay buffer's ``state_dict``, its storage cut to the rows written (the rest of a
        ``LazyTensorStorage`` is uninitialized memory: neither needed nor deterministic)."""
        state = to_plain(self.replay.state_dict())
        n = state["_storage"]["_len"]
        if "_storage" in state["_storage"]:
            state["_storage"]["_storage"] = {k: v[:n] for k, v in state["_storage"]["_storage"].items()}
        return state

    def _load_replay(self, state: dict) -> None:
        if not state["_storage"].get("_len"):
            return   # nothing was stored yet: this learner's empty buffer is that one
        state = from_plain(state, self.device)
        rows = state["_storage"].get("_storage")
        if rows:
            n = state["_storage"]["_len"]
            rows = {k: v[:n] for k, v in rows.items()}
            if len(self.replay) == 0:   # a fresh storage is made by its first write: write the rows
                self.replay.extend(self.TensorDict(rows, batch_size=[n]).unflatten_keys("."))
            cap = self.algo.replay.capacity   # back to full capacity (rows past those written are never read)
            full = self.TensorDict({k: self.torch.cat([v, v.new_zeros((cap - n, *v.shape[1:]))])
                                    for k, v in rows.items()}, batch_size=[cap]).unflatten_keys(".")
            state["_storage"]["_storage"] = full.to_dict()   # nested, as the storage's keys are
        self.replay.load_state_dict(state)   # the rows again, the write cursor, the sampler's state
        if state.get("_rng") is not None:   # (generator state, device): the sampling stream's state
            self.generator.set_state(state["_rng"][0])
        self.replay.set_rng(self.generator)   # loading made the buffer a generator of its own

    def load(self, snapshot: dict) -> None:
        """A :meth:`publish` or :meth:`export` snapshot of a learner of this shape (``ValueError`` else)."""
        if not isinstance(snapshot, dict) or snapshot.get("kind") != KIND:
            got = snapshot.get("kind") if isinstance(snapshot, dict) else type(snapshot).__name__
            raise ValueError(f"not a neural gate's network (kind {got!r})")
        theirs = {k: snapshot.get(k) for k in self.shape}
        if theirs != self.shape:
            raise ValueError(f"a network of {theirs}, this config's is {self.shape}")
        try:
            self.net.load_state_dict(from_plain(snapshot["net"], self.device))
            if "learner" in snapshot:
                learner = snapshot["learner"]
                self.loss.load_state_dict(from_plain(learner["loss"], self.device))
                self.optim.load_state_dict(from_plain(learner["optim"]))
                self.updater.load_state_dict(from_plain(learner["updater"]))
                self._load_replay(learner["replay"])
        except (RuntimeError, KeyError, TypeError) as err:
            raise ValueError(f"unusable network state ({str(err).splitlines()[0]})") from None
        self.episodes = int(snapshot["episodes"])
        self._circulate()
