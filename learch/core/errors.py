"""The one exception type for user mistakes: bad files, bad arguments, bad uploads.

Its message is one line that names the file (or argument) and the field; the CLI prints it and
exits with status 2, the app shows it as a notification. Anything else is a bug.
"""


class UserError(ValueError):
    """A mistake in something the user gave us; ``str(error)`` is the one-line message."""
