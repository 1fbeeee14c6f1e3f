"""``python -m aseleaf.cli``: the ``aseleaf`` command."""

from .main import main

raise SystemExit(main())
