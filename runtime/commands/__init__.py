"""Subcommands of the lieavg CLI, one module each."""
