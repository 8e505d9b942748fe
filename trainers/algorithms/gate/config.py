"""Config of the 5-on-4 gate algorithms: what every gate learner shares, and the tabular gate's own."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mas.gate import Gate
from trainers.schema import AlgoConfig, StrictModel


class PretrainConfig(StrictModel):
    trials: int = Field(3000, gt=0, description="Random-behaviour episodes the modules are trained on.")
    seed: int = Field(1_000_000, ge=0, description="Env seed of pretrain episode k is seed + k.")
    gamma: float = Field(0.95, ge=0.0, lt=1.0, description="Modules' discount per second.")
    scatter: bool = Field(True, description="Every other pretrain episode starts from a scattered scene.")
    cache: str = Field("runs/cache", description="Folder of the cached module artifacts.")


class Thresholds(StrictModel):
    """Binarization: a value >= its threshold is bit 1."""

    pass_value: float = Field(0.7, description="V_pass (estimated reception probability).")
    shot_value: float = Field(0.2, description="V_shoot (discounted scoring probability).")
    receive_value: float = Field(0.1, description="V_receive of a reconstructed receiver view.")


class GateConfig(AlgoConfig):
    """What every gate learner over the pretrained behaviour modules shares (paper §4)."""

    estimators: bool = Field(True, description="Receivers' state value estimators among the gate's "
                             "inputs (9 values, 512 binarized states) or not (5 values, 32 states).")
    epsilon: float = Field(0.2, ge=0.0, le=1.0, description="Random-action rate while learning.")
    thresholds: Thresholds = Field(default_factory=Thresholds)
    pretrain: PretrainConfig = Field(default_factory=PretrainConfig)
    image_every: int = Field(0, ge=0, description="A top-view image of the episode every N trials "
                             "(TensorBoard train/episode); 0: none.")
    window: int = Field(100, gt=0, description="Trials of the train/*_rate scalars.")


class TabularGateConfig(GateConfig):
    """The paper's gate: semi-Markov Q-learning over the binarized values, tables circulated."""

    name: Literal["gate"] = "gate"
    alpha: float = Field(0.1, gt=0.0, le=1.0, description="Gate learning rate (with alpha_schedule "
                         "'visits': its floor).")
    alpha_schedule: Literal[Gate.SCHEDULES] = Field(  # type: ignore[valid-type]
        "constant", description="Step size of the gate's Q update: 'constant' alpha, or 'visits': "
        "max(alpha, 1/n) for an entry's n-th update (a sample average; see mas.gate).")
    gamma: float = Field(0.99, ge=0.0, le=1.0, description="Gate discount per second (semi-Markov).")
    q_init: float = Field(0.0, description="Initial gate Q.")


class ReplayConfig(StrictModel):
    """The team's shared replay: torchrl's ``TensorDictReplayBuffer`` on a ``LazyTensorStorage``."""

    capacity: int = Field(100_000, gt=0, description="Transitions kept (oldest overwritten first).")
    batch_size: int = Field(64, gt=0, description="Transitions per DQN update.")
    warmup: int = Field(500, ge=0, description="Transitions stored before the first update.")
    prioritized: bool = Field(False, description="torchrl's PrioritizedSampler (needs torchrl's C++ "
                              "extension) instead of uniform sampling.")
    alpha: float = Field(0.6, ge=0.0, description="Prioritized: priority exponent.")
    beta: float = Field(0.4, ge=0.0, description="Prioritized: importance-weight exponent.")


class NeuralGateConfig(GateConfig):
    """A torchrl DQN gate: an MLP Q-network over the 9 state values or the passer's raw observation."""

    name: Literal["neural_gate"] = "neural_gate"
    input: Literal["values", "obs"] = Field(
        "values", description="The network's input: 'values', the gate's state values before "
        "binarization (what the tabular gate sees); 'obs', the passer's raw observation (no abstraction).")
    hidden: list[int] = Field(default_factory=lambda: [64, 64], description="Hidden layer widths of the MLP.")
    gamma: float = Field(0.99, ge=0.0, le=1.0, description="Discount per simulated second (semi-Markov: "
                         "a decision that lasted tau s is discounted by gamma ** tau).")
    lr: float = Field(1e-3, gt=0.0, description="Adam learning rate.")
    loss: Literal["l2", "smooth_l1"] = Field("l2", description="DQNLoss's distance: l2 regresses on the "
                                             "mean return, smooth_l1 (Huber) nearer its median.")
    double_dqn: bool = Field(True, description="Double DQN: the online network picks the next action, "
                             "the target network values it.")
    target: Literal["soft", "hard"] = Field("soft", description="Target network: SoftUpdate (Polyak) or "
                                            "HardUpdate (a copy every target_interval updates).")
    target_eps: float = Field(0.995, gt=0.0, lt=1.0, description="SoftUpdate: target <- eps * target + "
                              "(1 - eps) * online, each update.")
    target_interval: int = Field(500, gt=0, description="HardUpdate: updates between copies.")
    update_every: Literal["decision", "episode"] = Field(
        "decision", description="When the optimizer steps: 'decision', updates_per_step updates per "
        "stored decision (after the episode, so nothing changes during it); 'episode', updates_per_step "
        "per episode.")
    updates_per_step: int = Field(1, gt=0, description="DQN updates per decision or per episode.")
    replay: ReplayConfig = Field(default_factory=ReplayConfig)
    device: Literal["auto", "cpu", "cuda"] = Field(
        "cpu", description="Where the master learns: 'auto' is cuda where present, else cpu; players act "
        "on cpu (a one-sample forward is fastest there, and Ray workers have no GPU).")
