"""``python -m experiments.tmf``: the same as ``target-tracker experiment tmf``."""

from experiments.tmf.cli import main

raise SystemExit(main())
