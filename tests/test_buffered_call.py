"""``BufferedCall``: a Function through its buffers gives what its plain call gives.

The reference is CasADi's own Python call (DM conversion), on a Function with a structurally
sparse output (a zero the expression graph never computes) and a dense one.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pcs_sym.buffered_call import BufferedCall


def _sparse_function() -> ca.Function:
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 3)
    y = ca.SX(4, 1)  # rows 0 and 2 structurally zero
    y[1] = t * x[0]
    y[3] = ca.sin(x[1]) + x[2] ** 2
    M = ca.SX(2, 2)
    M[0, 1] = x[0] * x[1]  # a sparse matrix output, one nonzero off the diagonal
    return ca.Function("f", [t, x], [y, M, ca.vertcat(t, x)])


def test_sparse_and_dense_outputs_equal_the_plain_call():
    f = _sparse_function()
    assert not f.sparsity_out(0).is_dense() and f.nnz_out(0) == 2
    call = BufferedCall(f)
    for t, x in [(0.5, [1.0, 2.0, 3.0]), (-2.0, [0.3, -1.0, 4.0])]:
        got = call(np.array([t]), np.array(x))
        want = [np.asarray(ca.densify(v)) for v in f(t, x)]
        for g, w in zip(got, want, strict=True):
            assert g.shape == w.shape
            np.testing.assert_array_equal(g, w)


def test_wrong_arguments_are_refused():
    call = BufferedCall(_sparse_function())
    with pytest.raises(ValueError, match="expected 2 inputs, got 1"):
        call(np.array([0.0]))
    with pytest.raises(ValueError, match="input i1 expected 3 values, got 4"):
        call(np.array([0.0]), np.zeros(4))
