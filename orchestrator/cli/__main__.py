"""`python -m orchestrator.cli …`: the `parkour` command without its console script."""

from orchestrator.cli import app

app()
