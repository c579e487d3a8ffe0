"""The one exception type for bad user input.

Library entry points raise :class:`InputError` (a ``ValueError``) with a message that
names the offending argument; the CLI turns it into exit status 2 and one line.
"""


class InputError(ValueError):
    """Invalid argument or data passed by the user; the message names the argument."""
