"""``python -m server`` is ``auv-studio``."""

from server.cli import main

raise SystemExit(main())
