"""The two-layer system of the paper's §4 on the 5-on-4 game: behaviour modules and receivers' state value
estimators below, a gate learner on top, circulated among the five attackers after each episode.

- :mod:`.behaviours`: the a-priori lower layer (pass, shoot and receive modules over egocentric
  features), its pretraining and cache;
- :mod:`.learner`: the seam, what a gate learner sees of a decision (:class:`~.learner.Features`: the 9
  state values, their bits, the passer's observation) and must do (:class:`~.learner.GateLearner`);
- :mod:`.team` the five attackers and the play loop, :mod:`.plugin` a gate learner as an algorithm;
- :mod:`.tabular`: the paper's gate, algorithm ``gate``: semi-Markov Q-learning over the binarized
  values (V_pass >= 0.7, V_shoot >= 0.2, V_receive >= 0.1 by default: ``algo.thresholds``), tables
  circulated by summing the teammates' deltas.
- :mod:`.neural`: algorithm ``neural_gate``, a torchrl DQN over the 9 values or the passer's raw
  observation (``algo.input``), the team's network learned from a shared replay and circulated after
  each episode; players act on the master version they are given (``learns_while_playing=False``).

Adding a gate learner: a module beside these with its config (a ``GateConfig`` subclass whose ``name``
is ``Literal["mine"]``) and a class with ``act``, ``learn_episode``, ``export``, ``load``, listed in
:data:`ALGORITHMS` as ``gate_algorithm("mine", MyConfig, MyLearner)``; then ``algo.name: mine``.
"""

from trainers.algorithms.gate.config import NeuralGateConfig, TabularGateConfig
from trainers.algorithms.gate.neural import NeuralGate   # torch, torchrl: imported by its constructor only
from trainers.algorithms.gate.plugin import gate_algorithm
from trainers.algorithms.gate.tabular import TabularGate

ALGORITHMS = [gate_algorithm("gate", TabularGateConfig, TabularGate),
              gate_algorithm("neural_gate", NeuralGateConfig, NeuralGate, learns_while_playing=False)]
