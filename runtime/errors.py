"""Errors the user can fix: reported by the CLI on one line with exit code 2."""


class UsageError(ValueError):
    """Bad command-line input or an impossible request (what was wrong, what is allowed)."""
