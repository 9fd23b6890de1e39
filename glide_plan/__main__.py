"""``python -m glide_plan`` runs the ``glide`` command line."""

from glide_plan.cli.app import app

app()
