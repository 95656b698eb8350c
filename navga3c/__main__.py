"""``python -m navga3c`` is the ``navga3c`` command."""

from navga3c.cli import app

app()
