"""Errors that the command line turns into a one-line message and exit code 2."""


class MfiInputError(ValueError):
    """Bad user input (preset file, option value). The message is one line and says the fix."""
