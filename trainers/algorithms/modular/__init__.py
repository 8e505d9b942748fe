"""The modular learning system of the paper (§2–3): tabular forward-model modules with a reliability gate.

Every agent listed under ``algo.learners`` hosts a ``mas.ModularAgent`` (:mod:`.config` declares it,
:mod:`.team` plays it); the others follow their script. Trial k is played from
``env.reset(seed=episode_seed(seed, k), options={"trial": k})`` (the trial number drives the 3-on-1
interceptor schedule). Each transition is observed with its duration in simulated seconds (semi-Markov
discount). After the run the learned tables are saved to ``tables.mas`` in the run folder (versioned,
atomic; ``mas eval RUN_DIR`` reads them).

Logged per trial (metrics.jsonl and TensorBoard ``train/...``): outcome, passes, frames, the scripted
interceptor's side, and per learner (a key named after the agent, e.g. ``"passer_0"``; TensorBoard
``train/passer_0/module``, ``train/passer_0/n_modules``, ``train/passer_0/reliability/0``, ...,
``train/passer_0/prediction_error``) the module used most in the trial, the steps per module, the
number of modules, each module's reliability at the end of the trial and the mean model prediction
error (1 - P(s'|s,a) under the module that acted).

``evaluate`` (``mas eval``) loads ``tables.mas``, turns learning off, applies the per-agent module
restriction and plays evaluation trials. How it runs in process and on Ray: :mod:`.plugin`.
"""

from trainers.algorithms.modular.plugin import ModularAlgorithm

ALGORITHMS = [ModularAlgorithm()]
