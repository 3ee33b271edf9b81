"""Errors a user can act on. The CLI prints them as one line without a traceback."""


class ArplaceError(Exception):
    """Base of the project's own errors; the message names the problem."""
