"""One JSON object per measuring command, always valid JSON.

``json.dumps`` writes ``NaN`` and ``Infinity`` for non-finite floats, which are not JSON;
:func:`dumps` writes ``null`` in their place (numpy scalars and arrays become numbers and
lists).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["finite_or_none", "dumps"]


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every non-finite float (at any depth) replaced by ``None``."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite_or_none(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any, **kwargs) -> str:
    """``json.dumps`` of :func:`finite_or_none` ``(obj)`` (never NaN or Infinity)."""
    return json.dumps(finite_or_none(obj), allow_nan=False, **kwargs)
