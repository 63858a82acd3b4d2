"""How well the appearance model tells one real person from another: the measurement behind
``tracking.appearance_min`` (see :mod:`experiments.appearance.pairs`)."""
