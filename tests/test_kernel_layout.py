"""The packed-array layouts of the compiled kernels (:mod:`dextgen_ctrl.kernel_layout`)."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from dextgen_ctrl import ik_kernel as K
from dextgen_ctrl.envs import step_kernel as SK
from dextgen_ctrl.kernel_layout import layout


def test_offsets_and_size_follow_the_fields() -> None:
    lay = layout("X", ["A", ("B", 3), "C"])
    assert lay.A == 0 and lay.B == slice(1, 4) and lay.C == 4 and lay.SIZE == 5
    a = lay.fill(np.zeros(lay.SIZE), complete=True, A=1.0, B=[2.0, 3.0, 4.0], C=5.0)
    np.testing.assert_array_equal(a, [1, 2, 3, 4, 5])
    with pytest.raises(KeyError, match="missing"):
        lay.fill(np.zeros(lay.SIZE), complete=True, A=1.0)
    with pytest.raises(KeyError, match="no field"):
        lay.fill(np.zeros(lay.SIZE), D=1.0)
    with pytest.raises(ValueError):
        layout("Y", ["A", "A"])


def test_a_layout_is_a_compile_time_constant_in_numba() -> None:
    lay = layout("Z", [("P", 3), "S"])

    @njit
    def read(x: np.ndarray) -> float:
        return x[lay.P].sum() + x[lay.S] + x[lay.P.start + 1] + lay.SIZE

    assert read(np.arange(4.0)) == 0 + 1 + 2 + 3 + 1 + 4


def test_kernel_layouts_cover_their_arrays() -> None:
    """Each packed array is its fields, in order, without gaps (the kernels' scratch is large
    enough for the 7 arm joints)."""
    for lay in (K.VL, K.PL, K.SL, K.TL, K.BL, K.WSL, K.IWSL, SK.AIL, SK.AFL, SK.OIL, SK.GPL):
        at = 0
        for v in lay[:-1]:
            start, stop = (v.start, v.stop) if isinstance(v, slice) else (v, v + 1)
            assert start == at
            at = stop
        assert at == lay.SIZE
    assert K.WSL.QP.stop - K.WSL.QP.start >= 72 + 13 * 7 + 7 * 7
    assert K.WSL.BOX.stop - K.WSL.BOX.start >= 2 * 7 * 7 + 4 * 7
