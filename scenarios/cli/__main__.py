"""``python -m scenarios.cli``: the ``truck-suspension`` command."""

from scenarios.cli import main

raise SystemExit(main())
