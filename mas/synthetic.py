"""Small explicit MDPs that generate transitions, for tests and benchmarks of the learners.

They stand in for a game whose dynamics depend on the other agent's policy: two ``ring`` MDPs
that shift the state in opposite directions play the role of "interceptor blocks left / right".
Each (s,a) has ``k`` listed successors with probabilities, plus an optional ``noise`` chance of a
uniform jump, a fixed reward, a fixed duration tau and an episode-end probability.
"""
from __future__ import annotations

import numpy as np

from mas.forward_model import Transition


class TabularMDP:
    """succ[S,A,k] / probs[S,A,k] successor lists, R[S,A], tau[S,A], p_done[S,A], jump ``noise``."""

    def __init__(self, succ, probs, R, tau=None, p_done=None, noise: float = 0.0):
        self.succ = np.asarray(succ, dtype=np.int64)
        self.probs = np.asarray(probs, dtype=float)
        self.n_states, self.n_actions, _ = self.succ.shape
        shape = (self.n_states, self.n_actions)
        self.R = np.broadcast_to(np.asarray(R, dtype=float), shape)
        self.tau = np.broadcast_to(np.asarray(1.0 if tau is None else tau, dtype=float), shape)
        self.p_done = np.broadcast_to(np.asarray(0.0 if p_done is None else p_done, dtype=float), shape)
        self.noise = float(noise)
        if not np.allclose(self.probs.sum(axis=2), 1.0):
            raise ValueError("successor probabilities must sum to 1 for every (s,a)")

    @classmethod
    def ring(cls, n_states: int, n_actions: int, direction: int = 1, noise: float = 0.05,
             reward_state: int = 0, p_done: float = 0.0) -> "TabularMDP":
        """Action a moves the state by ``direction * (a + 1)`` around a ring; reward 1 for entering
        ``reward_state``."""
        s = np.arange(n_states)[:, None, None]
        a = np.arange(n_actions)[None, :, None]
        succ = (s + direction * (a + 1)) % n_states
        R = (succ[:, :, 0] == reward_state).astype(float)
        return cls(succ, np.ones_like(succ, dtype=float), R, p_done=p_done, noise=noise)

    @classmethod
    def random(cls, n_states: int, n_actions: int, k: int, rng, p_done: float = 0.0) -> "TabularMDP":
        """k random successors per (s,a) with Dirichlet(1) probabilities and N(0,1) rewards."""
        succ = rng.integers(n_states, size=(n_states, n_actions, k))
        probs = rng.dirichlet(np.ones(k), size=(n_states, n_actions))
        R = rng.normal(size=(n_states, n_actions))
        return cls(succ, probs, R, p_done=p_done)

    def step(self, s: int, a: int, rng) -> tuple[float, int, float, bool]:
        """Sample (r, s2, tau, done) from (s, a)."""
        done = bool(self.p_done[s, a] > 0 and rng.random() < self.p_done[s, a])
        if self.noise > 0 and rng.random() < self.noise:
            s2 = int(rng.integers(self.n_states))
        else:
            k = self.succ.shape[2]
            s2 = int(self.succ[s, a, 0 if k == 1 else rng.choice(k, p=self.probs[s, a])])
        return float(self.R[s, a]), s2, float(self.tau[s, a]), done

    def transitions(self, n: int, rng, s0: int = 0) -> list[Transition]:
        """``n`` transitions under the uniform random policy; episodes restart at a random state."""
        out, s = [], s0
        for _ in range(n):
            a = int(rng.integers(self.n_actions))
            r, s2, tau, done = self.step(s, a, rng)
            out.append(Transition(s, a, r, s2, tau, done))
            s = int(rng.integers(self.n_states)) if done else s2
        return out
