"""The algorithms: one module or package each, listing its ``trainers.algorithm.Algorithm`` s in ``ALGORITHMS``.

``random_policy`` (the random baseline), ``modular`` (the paper's §2–3 learners), ``gate`` (the §4 gate
learners over the pretrained behaviour modules). :mod:`trainers.registry` imports every module here on
first use.
"""
