"""``python -m yawq``: the same as the ``yawq`` command (signal handlers first)."""

from .entry import entry

entry()
