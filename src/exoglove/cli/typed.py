"""Which flags a person typed on the command line: a named task takes the value of every field a typed flag names,
even one that equals the command's default (``--task residual --object-assist 0``), and nothing else of the
command's defaults."""

from __future__ import annotations

import contextvars
from collections.abc import Sequence

#: The field names the running command's typed flags name (set by :func:`exoglove.cli.main`).
TYPED_FIELDS: contextvars.ContextVar[frozenset[str]] = contextvars.ContextVar("typed_fields", default=frozenset())


def typed_fields(argv: Sequence[str]) -> frozenset[str]:
    """Field names of the flags in ``argv`` (``--object-assist 0``, ``--object-assist=0`` and ``--no-flag`` name
    ``object_assist`` and ``flag``; with tyro's omitted prefixes a flag names one field)."""
    names = set()
    for arg in argv:
        if arg.startswith("--") and len(arg) > 2:
            name = arg[2:].split("=", 1)[0].replace("-", "_")
            names.add(name)
            if name.startswith("no_"):
                names.add(name[3:])
    return frozenset(names)
