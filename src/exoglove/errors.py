"""The errors a user can fix: bad input, a missing or damaged file, an unwritable folder.

The command line prints them as one line and exits with status 2; anything else is a bug and keeps
its traceback. ``UserError`` derives from ``ValueError`` so that code catching the latter still works.
"""


class UserError(ValueError):
    """Input the user gave (a file, a field, a folder) is not valid; the message names it and what is valid."""
