"""Text from files and scenarios made safe for the terminal: no escape sequences, no rich markup.

Names come from user files (a scenario's ``name``, a field feature's attributes). Printed raw, an ANSI
escape sequence would drive the terminal (move the cursor, retitle the window, hide text) and a ``[/bold]``
would make rich raise a ``MarkupError``.
"""

from __future__ import annotations

import re

from rich.markup import escape

#: C0 controls but tab, DEL, and C1 controls (``\x9b`` is a one-byte CSI on some terminals)
_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f-\x9f]")


def plain(text: object) -> str:
    """``text`` with every control character shown as a visible escape (``\\x1b``), newlines too.

    >>> plain("field\\x1b[2Jname\\n")
    'field\\\\x1b[2Jname\\\\n'
    """
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], str(text))


def markup_safe(text: object) -> str:
    """:func:`plain`, then rich markup escaped, for titles and cells of rich tables.

    >>> markup_safe("[/bold] farm")
    '\\\\[/bold] farm'
    """
    return escape(plain(text))
