"""The one exception type the CLI turns into a one-line message and exit code 2.

Anything a user can get wrong (a spec, a player name, a checkpoint, a path, a config) raises a
subclass of :class:`UserError`; every other exception is a bug and keeps its traceback.
"""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: the message says what is wrong and, where it can, what would be right."""
