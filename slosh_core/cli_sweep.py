"""CLI commands of the sweep engine (``slosh sweep``, ``slosh bench``)."""


def register(command) -> None:
    """Add this module's subcommands through ``command(name, func, help) -> subparser``."""
