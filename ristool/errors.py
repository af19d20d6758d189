"""The one exception type that reaches the user as a one-line message (exit code 2)."""


class RistoolError(Exception):
    """A problem with the user's input: a config key, a value, or a file.

    The message must name the key or file and say what was expected; the CLI prints it on one line,
    without a traceback, and exits with code 2.
    """
