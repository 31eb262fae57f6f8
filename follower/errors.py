"""User-facing errors: one line, naming the file and field, exit code 2 (no traceback)."""

from __future__ import annotations


class UserError(Exception):
    """A problem with the user's input (a scene file, an image, a command-line value).

    The command-line front end prints ``str(error)`` on one line to stderr and exits 2.
    Build messages as ``"<file>:<line>: <field>: <what is wrong>"`` where those are known
    (see :func:`format_location`).
    """

    exit_code = 2


def format_location(path: str | None, line: int | None = None, field: str | None = None) -> str:
    """``file:line: field:`` prefix for a :class:`UserError` message (parts omitted if None)."""
    parts = []
    if path:
        parts.append(f"{path}:{line}" if line is not None else str(path))
    if field:
        parts.append(field)
    return ": ".join(parts)


def one_line(text: str) -> str:
    """``text`` with every non-printable character (line breaks, control characters, line
    and record separators) escaped, so it prints as exactly one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))
