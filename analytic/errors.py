"""The one exception type for bad user input (the CLI turns it into exit status 2)."""

__all__ = ["InputError"]


class InputError(ValueError):
    """A value given by the user that is not allowed; ``str()`` is a one-line message."""
