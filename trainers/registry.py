"""The algorithm registry: ``algo.name`` -> its :class:`trainers.algorithm.Algorithm`.

Every module or package directly under :mod:`trainers.algorithms` lists its algorithms in a module-level
``ALGORITHMS`` (a list of ``Algorithm`` instances); the registry imports them the first time it is asked.
So adding an algorithm is adding one module (see :mod:`trainers.algorithm` for what it declares, and
``trainers/algorithms/random_policy.py`` for the smallest one). Algorithms never import the registry:
the runner, in process or on Ray, is handed the algorithm it runs. :func:`register` adds one from
elsewhere (a plug-in of one's own, a test's).

Keep heavy imports (torch, torchrl) out of an algorithm module's top level: every ``mas`` call imports
all of them.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from trainers.algorithm import Algorithm

_ALGOS: dict[str, Algorithm] = {}
_discovered = False


def register(algorithm: Algorithm) -> Algorithm:
    """Register ``algorithm`` under its ``name`` (its config's ``name`` must default to it)."""
    name = algorithm.name
    if algorithm.config.model_fields["name"].default != name:
        raise ValueError(f"{algorithm.config.__name__}.name must default to {name!r}")
    if name in _ALGOS and _ALGOS[name] is not algorithm:
        raise ValueError(f"algorithm {name!r} is already registered ({type(_ALGOS[name]).__qualname__})")
    _ALGOS[name] = algorithm
    return algorithm


def unregister(name: str) -> None:
    """Drop algorithm ``name`` (a plug-in that is done, e.g. at the end of a test)."""
    _ALGOS.pop(name, None)


def _discover() -> None:
    global _discovered
    if not _discovered:
        _discovered = True
        package = importlib.import_module("trainers.algorithms")
        for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
            for algorithm in getattr(importlib.import_module(info.name), "ALGORITHMS", ()):
                register(algorithm)


def algo_names() -> list[str]:
    """Names of the registered algorithms, sorted."""
    _discover()
    return sorted(_ALGOS)


def get_algo(name: str) -> Algorithm:
    """The algorithm ``name`` (``KeyError`` if none)."""
    _discover()
    return _ALGOS[name]
