"""``python -m bench`` is the same as the ``enginebench`` console script."""

from .cli import main

raise SystemExit(main())
