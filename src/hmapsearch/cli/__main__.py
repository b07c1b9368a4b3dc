"""``python -m hmapsearch.cli``: the ``hmapsearch`` command."""

from hmapsearch.cli.main import main

raise SystemExit(main())
