"""Errors a user can cause in the application layer: printed as one line, exit code 2."""


class UsageError(Exception):
    """A wrong option or argument: printed as one line, exit code 2."""
