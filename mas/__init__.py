"""mas: the tabular modular learning system (forward models, DP planners, reliability gate).

Public API: ``Discretizer`` (observation -> state), ``ForwardModel``, ``Planner``, ``LearningModule``, ``ModularAgent``, ``Transition``,
``save``, ``load``, ``CorruptSnapshotError``.  Pure numpy/scipy: no physics, Ray or torch here.
"""
from mas import _numba_cache

_numba_cache.install()   # before any kernel compiles: processes compiling at once share numba's cache safely

from mas.abstraction import Discretizer
from mas.forward_model import ForwardModel, Transition
from mas.modular_agent import ModularAgent
from mas.module import LearningModule
from mas.persist import CorruptSnapshotError, load, save
from mas.planner import Planner

__all__ = ["Discretizer", "ForwardModel", "Planner", "LearningModule", "ModularAgent", "Transition",
           "save", "load", "CorruptSnapshotError"]
