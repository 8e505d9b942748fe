"""Experiments: one module per algorithm, each registering itself with ``trainers.registry.register_algo``.

Every module here is imported by the registry on first use (see :mod:`trainers.registry`).
"""
