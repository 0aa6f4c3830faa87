"""``python -m excavator``: the command line, as the ``excavator`` script."""

from .cli import main

raise SystemExit(main())
