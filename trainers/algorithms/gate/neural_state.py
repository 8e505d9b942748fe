"""torch state dicts as plain snapshots and back: what ``mas.save`` may hold (containers, numbers, numpy).

A network's, an optimizer's, a target updater's or a replay buffer's ``state_dict()`` nests dicts (some
with int keys: an optimizer's per-parameter state), lists, tuples, numbers, strings and tensors.
:func:`to_plain` makes every tensor a numpy array and every dict with a key that is not a str a
``{PAIRS: [[key, value], ...]}``; :func:`from_plain` undoes both (every numpy array becomes a tensor,
on ``device``), so ``load_state_dict(from_plain(to_plain(m.state_dict())))`` restores ``m`` exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

PAIRS = "__pairs__"   # a dict whose keys are not all str, as its (key, value) pairs


def to_plain(obj: Any) -> Any:
    """``obj`` with tensors as numpy arrays (copies, on the CPU) and non-str-keyed dicts as pairs."""
    if hasattr(obj, "detach") and hasattr(obj, "numpy"):   # a torch.Tensor (torch is not imported here)
        return obj.detach().cpu().numpy().copy()
    if hasattr(obj, "to_dict") and hasattr(obj, "batch_size"):   # a TensorDict
        return to_plain(obj.to_dict())
    if isinstance(obj, dict):
        if all(isinstance(k, str) for k in obj):
            return {k: to_plain(v) for k, v in obj.items()}
        return {PAIRS: [[k, to_plain(v)] for k, v in obj.items()]}
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_plain(v) for v in obj)
    return obj


def from_plain(obj: Any, device=None) -> Any:
    """The inverse of :func:`to_plain`: numpy arrays become tensors (on ``device``), pairs dicts again."""
    import torch

    if isinstance(obj, np.ndarray):
        return torch.from_numpy(obj.copy()).to(device) if device is not None else torch.from_numpy(obj.copy())
    if isinstance(obj, dict):
        if set(obj) == {PAIRS}:
            return {k: from_plain(v, device) for k, v in obj[PAIRS]}
        return {k: from_plain(v, device) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(from_plain(v, device) for v in obj)
    return obj
