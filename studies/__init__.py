"""Investigations that back a claim of the docs (``docs/studies.md``): each module is one study, run as
``mas study NAME [ARGS]`` or ``python -m studies.NAME [ARGS]`` from a checkout; a module named ``_...``
is a study's helper. They read ``configs/`` and ``runs/cache`` of the checkout, so they are not part of
the installed package."""
