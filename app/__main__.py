"""``python -m app`` is the same as the ``target-tracker`` command."""

from app.cli import main

raise SystemExit(main())
