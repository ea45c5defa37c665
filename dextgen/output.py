"""How a command prints its result: one JSON object with ``--json`` (``null`` for NaN,
:func:`policies.jsonout.dumps`), else a ``key: value`` line a field."""

from __future__ import annotations

from typing import Any

from policies.jsonout import dumps as finite_json

__all__ = ["print_result"]


def print_result(result: dict[str, Any], as_json: bool) -> None:
    """``result`` on stdout, as one JSON object (``as_json``) or a ``key: value`` line a field."""
    if as_json:
        print(finite_json(result))
    else:
        for k, v in result.items():
            print(f"{k}: {v}")
