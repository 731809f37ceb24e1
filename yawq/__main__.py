"""``python -m yawq``: the same as the ``yawq`` command."""

from .cli import app

app(prog_name="yawq")
