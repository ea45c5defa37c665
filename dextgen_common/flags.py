"""Command-line flags that carry a JSON object (``--env-kwargs '{"n_eigengrasps": 7}'``)."""

from __future__ import annotations

import json


def json_dict(text: str | None, flag: str) -> dict:
    """The JSON object of ``text`` (``{}`` for ``None`` or empty); a ``ValueError`` naming
    ``flag`` when it is not valid JSON or not an object."""
    if text is None or not text.strip():
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{flag}: not valid JSON ({e})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag}: expected a JSON object, got {text!r}")
    return value
