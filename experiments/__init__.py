"""Research experiments: reproductions of papers in simulation, kept out of the product.

Each experiment uses the product (``app``, ``perception``, ``sim_fixtures``); nothing in ``app/``, ``behaviours/`` or
``perception/`` imports this package, except ``app/cli.py``, which imports an experiment's command line lazily,
inside the ``experiment`` command.

* :mod:`experiments.tmf`: the TMF paper's Tables IV, V and VII (``target-tracker experiment tmf``; the README's
  "Multi-robot thermal fusion" section).
"""
