"""Exceptions that carry a user-facing message.

Every error a user can cause (bad file, bad option, bad label) is raised as a
:class:`HdabenchError` whose message names the file or field and the fix. The CLI
prints the message as one line and exits with code 2.
"""

from __future__ import annotations


class HdabenchError(Exception):
    """An error caused by user input; ``str(err)`` is the one-line message."""


class InputError(HdabenchError):
    """A file, option or parameter given by the user is unusable."""


class IntegrityError(HdabenchError):
    """A stored file does not match the hash recorded for it."""


def did_you_mean(name: str, choices: list[str]) -> str:
    """Return a ``did you mean ...?`` suffix for an unknown ``name`` (may be empty)."""
    import difflib

    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.5)
    known = ", ".join(sorted(choices))
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"{hint} (known: {known})"
