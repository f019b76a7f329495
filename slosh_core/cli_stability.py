"""CLI commands of the stability analysis (``slosh periodic``, ``slosh bifurcation``, ``slosh bifurcation-set``)."""


def register(command) -> None:
    """Add this module's subcommands through ``command(name, func, help) -> subparser``."""
