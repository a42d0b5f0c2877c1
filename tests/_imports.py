"""Every import statement of a Python source, read with ``ast`` (those inside functions
included): the one reader of tests/test_import_rules.py and tests/test_edge_rules.py."""

from __future__ import annotations

import ast


def imported_modules(source: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``source``. ``from hexfdi import x``
    counts as importing ``hexfdi.x`` (the submodule is imported); a relative import (hexfdi uses
    absolute imports only) is reported as '.x'."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = "." * node.level + (node.module or "")
            if mod == "hexfdi":
                out += [(node.lineno, f"hexfdi.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, mod))
    return out
