"""Layouts of the packed arrays the compiled (numba) kernels read.

A kernel takes its parameters packed into a few arrays (each numba argument costs a conversion
at the call). :func:`layout` describes one such array by its ordered fields and derives every
offset and the size, so no index is written by hand: a plain name is one entry (its attribute
is the index), ``(name, n)`` a run of ``n`` entries (its attribute is the slice). ``SIZE`` is
the array's length. The result is a named tuple of ints and slices, which numba compiles as a
constant when a kernel reads it as a global: ``S[SL.MAX_LEAD]`` costs what ``S[12]`` does.

Define a layout in the module of the kernels that read it: numba's on-disk cache (``cache=True``)
is keyed on that module's source, and a global is frozen into the cached code.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Iterable

import numpy as np

__all__ = ["layout"]


class _LayoutMethods:
    """What a layout adds to its named tuple (Python side only; the kernels read the fields)."""

    __slots__ = ()

    def fill(self, array: np.ndarray, complete: bool = False, **values: Any) -> np.ndarray:
        """Write ``values`` (field name -> value) into ``array`` along its last axis and return
        it; ``complete``: every field must be given (a field added later cannot be left unset)."""
        fields = self._fields[:-1]  # (the last is SIZE)
        unknown = set(values) - set(fields)
        if unknown:
            raise KeyError(f"{type(self).__name__} has no field {sorted(unknown)}; fields: {fields}")
        if complete and len(values) != len(fields):
            raise KeyError(f"{type(self).__name__}: missing {[f for f in fields if f not in values]}")
        for name, value in values.items():
            array[..., getattr(self, name)] = value
        return array


def layout(name: str, fields: Iterable[str | tuple[str, int]]) -> Any:
    """The layout of one packed array: a named tuple (type ``name``) with one attribute per
    field, in order (a plain name: its index; ``(name, n)``: its slice of ``n`` entries), then
    ``SIZE``, the total length, and the method :meth:`_LayoutMethods.fill`."""
    names: list[str] = []
    values: list[int | slice] = []
    at = 0
    for field in fields:
        fname, n = (field, None) if isinstance(field, str) else field
        if fname == "SIZE" or fname in names:
            raise ValueError(f"layout {name}: field name {fname!r} reserved or repeated")
        names.append(fname)
        if n is None:
            values.append(at)
            at += 1
        else:
            if n < 1:
                raise ValueError(f"layout {name}: field {fname!r} needs a positive length, got {n}")
            values.append(slice(at, at + n))
            at += n
    cls = type(name, (_LayoutMethods, namedtuple(name, [*names, "SIZE"])), {"__slots__": ()})
    return cls(*values, at)
