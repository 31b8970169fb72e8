"""Strain bases against numpy.polynomial and orthogonality by Gauss quadrature."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from numpy.polynomial import chebyshev as C
from numpy.polynomial import legendre as L
from numpy.polynomial import polynomial as P

from pcs_sym.bases import mode_selection, strain_basis
from pcs_sym.errors import ConfigError

S = np.linspace(0.0, 1.0, 23)
P_MAX = 7


def reference(kind: str, k: int, s: np.ndarray, derivative: int) -> np.ndarray:
    """d^j/ds^j of the k-th function, from numpy.polynomial (x = 2s − 1, d/ds = 2 d/dx)."""
    c = np.zeros(k + 1)
    c[k] = 1.0
    if kind == "monomial":
        return np.asarray(P.polyval(s, P.polyder(c, derivative)))
    if kind == "legendre":
        return np.asarray(2.0**derivative * L.legval(2 * s - 1, L.legder(c, derivative)))
    return np.asarray(2.0**derivative * C.chebval(2 * s - 1, C.chebder(c, derivative)))


@pytest.mark.parametrize("kind", ["legendre", "chebyshev", "monomial"])
@pytest.mark.parametrize("derivative", [0, 1, 2, 3])
def test_values_and_derivatives_match_numpy_polynomial(kind: str, derivative: int) -> None:
    basis = strain_basis(kind, P_MAX)
    got = basis.values(S, derivative)
    assert got.shape == (S.size, P_MAX + 1)
    for k in range(P_MAX + 1):
        ref = reference(kind, k, S, derivative)
        scale = max(1.0, float(np.abs(ref).max()))
        assert np.abs(got[:, k] - ref).max() <= 1e-12 * scale, (kind, k, derivative)


@pytest.mark.parametrize("kind", ["legendre", "chebyshev", "monomial", "constant"])
def test_symbolic_equals_numeric_and_its_ad_derivative(kind: str) -> None:
    p = 0 if kind == "constant" else 5
    basis = strain_basis(kind, p)
    s = ca.SX.sym("s")
    phi = basis.symbolic(s)
    f = ca.Function("f", [s], [phi, basis.symbolic(s, 1), ca.jacobian(phi, s)])
    for si in (0.0, 0.3, 0.77, 1.0):
        v, d, ad = (np.asarray(x).ravel() for x in f(si))
        np.testing.assert_allclose(v, basis.values(si)[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(d, basis.values(si, 1)[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ad, d, rtol=0, atol=1e-12)  # recurrence = CasADi AD


def test_shifted_legendre_orthogonality() -> None:
    x, w = L.leggauss(20)
    s, w = (x + 1) / 2, w / 2
    V = strain_basis("legendre", P_MAX).values(s)
    gram = V.T @ (w[:, None] * V)
    np.testing.assert_allclose(gram, np.diag(1.0 / (2 * np.arange(P_MAX + 1) + 1)), atol=1e-14)


def test_chebyshev_orthogonality_with_its_weight() -> None:
    # Gauss–Chebyshev nodes integrate f(x)/√(1 − x²) exactly for polynomial f of degree < 2n
    x, w = C.chebgauss(20)
    V = strain_basis("chebyshev", P_MAX).values((x + 1) / 2)
    gram = V.T @ (w[:, None] * V)
    expected = np.diag([np.pi] + [np.pi / 2] * P_MAX)
    np.testing.assert_allclose(gram, expected, atol=1e-13)


def test_Phi_layout_is_mode_major_and_strain_matrix_selects_modes() -> None:
    basis = strain_basis("legendre", 2)
    s = 0.3
    phi = basis.values(s)[0]
    Phi = basis.Phi(s, 2)
    np.testing.assert_array_equal(Phi[0, :3], phi)
    np.testing.assert_array_equal(Phi[1, 3:], phi)
    assert not Phi[0, 3:].any() and not Phi[1, :3].any()
    modes = [2, 3]  # kz, ex
    BPhi = basis.strain_matrix(s, modes)
    q = np.arange(1.0, 7.0)
    xi = BPhi @ q
    # kz(s) = Σ_k q_k φ_k(s); ex(s) = Σ_k q_{3+k} φ_k(s); others 0
    assert xi[2] == pytest.approx(phi @ q[:3], rel=1e-15)
    assert xi[3] == pytest.approx(phi @ q[3:], rel=1e-15)
    assert not xi[[0, 1, 4, 5]].any()
    sym = ca.Function("B", [], [basis.strain_matrix_symbolic(s, modes)])()["o0"]
    np.testing.assert_allclose(np.asarray(sym), BPhi, atol=1e-15)
    assert basis.names(["kz", "ex"]) == ["kz.0", "kz.1", "kz.2", "ex.0", "ex.1", "ex.2"]
    assert basis.dof(2) == 6


def test_constant_basis_is_pcs() -> None:
    pcs = strain_basis()
    np.testing.assert_array_equal(pcs.strain_matrix(0.7, [0, 1, 2, 3, 4, 5]), np.eye(6))
    assert pcs.values(S).tolist() == [[1.0]] * S.size
    assert not pcs.values(S, 1).any()
    assert pcs.names(["kz"]) == ["kz"]


@pytest.mark.parametrize(
    ("kind", "degree", "message"),
    [
        ("fourier", 2, "kind"),
        ("legendre", -1, "degree"),
        ("legendre", 1.5, "degree"),
        ("legendre", True, "degree"),
        ("constant", 2, "degree"),
    ],
)
def test_invalid_bases_raise_config_errors(kind: str, degree: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        strain_basis(kind, degree)  # type: ignore[arg-type]


def test_mode_selection_validates() -> None:
    np.testing.assert_array_equal(mode_selection([2]), np.eye(6)[:, [2]])
    with pytest.raises(ConfigError, match="strain_modes"):
        mode_selection([1, 1])
    with pytest.raises(ConfigError, match="strain_modes"):
        mode_selection([6])
