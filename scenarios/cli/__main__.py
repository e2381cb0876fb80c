"""``python -m scenarios.cli``: the ``truck-suspension`` command."""

from scenarios.cli.parser import main

raise SystemExit(main())
