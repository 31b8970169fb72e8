"""Independent reference solutions: beam theory and discrete PCS, numpy/scipy only.

The physics tests (``tests/``), the validation script (``benchmarks/validation.py``) and
the PyElastica benchmark (:mod:`pcs_sym.bench.peers.pyelastica`) compare pcs-sym with
these. Nothing here imports the rest of pcs_sym, so agreement with pcs-sym is evidence,
not a tautology; each reference is itself checked against a classical value or a second,
independent method in ``tests/test_reference.py`` (shooting, the elliptic-integral
solution, tabulated values).

Planar setting used throughout: a cantilever of length L clamped at s = 0 with its
tangent along +x, bending in the x-y plane; theta(s) is the angle of the tangent
from +x, positive towards +y (bending about +z).

Contents
--------
Continuum references (what PCS must converge to):
    reissner_cantilever          the one planar rod solver: Reissner's extensible,
                                 shearable rod (EA, GA finite) or the elastica (EA = GA
                                 = inf, the default), under a dead tip force and a
                                 uniform dead load along +y
    elastica_tip_load            inextensible, unshearable elastica, dead tip force
    elastica_tip_load_shooting   the same by shooting (independent check)
    elastica_tip_load_elliptic   the same tip from the elliptic-integral closed form
    elastica_distributed_load    elastica under a uniform dead load (own weight)
    euler_bernoulli_tip_deflection, circular_arc_tip, cantilever_bending_frequencies
Discretization-exact references (what PCS with N sections must give exactly):
    timoshenko_pcs_linear_tip_deflection   small-load PCS tip deflection (closed form)
    planar_pcs_statics                     nonlinear planar PCS equilibrium, own solver
    pcs_linear_bending_frequencies         Rayleigh-Ritz with piecewise-constant strain
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_bvp, solve_ivp
from scipy.linalg import eigh
from scipy.optimize import brentq, root
from scipy.special import ellipeinc, ellipkinc

__all__ = [
    "Elastica",
    "reissner_cantilever",
    "elastica_tip_load",
    "elastica_tip_load_shooting",
    "elastica_tip_load_elliptic",
    "elastica_distributed_load",
    "euler_bernoulli_tip_deflection",
    "circular_arc_tip",
    "cantilever_beta_L",
    "cantilever_bending_frequencies",
    "timoshenko_pcs_linear_tip_deflection",
    "PlanarPCSStatics",
    "planar_pcs_statics",
    "pcs_linear_bending_frequencies",
]


class Elastica(NamedTuple):
    """Deformed centreline of a planar cantilever.

    Attributes
    ----------
    x, y : ndarray
        Centreline coordinates at the arc lengths ``s`` (m).
    s : ndarray
        Arc lengths, from 0 (clamp) to L (tip).
    tip : ndarray, shape (2,)
        Tip position (x(L), y(L)).
    theta : ndarray
        Tangent angle at ``s`` (rad).
    """

    x: np.ndarray
    y: np.ndarray
    s: np.ndarray
    tip: np.ndarray
    theta: np.ndarray


# ---------------------------------------------------------------------------
# Continuum elastica
# ---------------------------------------------------------------------------


def _continuation_steps(load_parameter):
    """Number of continuation steps for a dimensionless load P L^2/EI + w L^3/EI."""
    return int(max(1, np.ceil(abs(load_parameter) / 0.5)))


def reissner_cantilever(L, EI, P=0.0, w=0.0, *, EA=np.inf, GA=np.inf, n=401, tol=1e-9):
    """Planar cantilever under a dead tip force P and a uniform dead load w, both along +y.

    The section at s carries the internal force n = (0, V) of the part beyond it,
    V = P + w (L - s). With theta the section angle, t = (cos theta, sin theta) and
    nu = (-sin theta, cos theta), the strains are eps = n.t / EA (stretch) and
    gamma = n.nu / GA (shear), the centreline r' = (1 + eps) t + gamma nu, and the moment
    balance is EI theta'' = -V x'; theta(0) = 0, theta'(L) = 0, r(0) = 0. With EA = GA =
    inf (the default) this is the elastica, EI theta'' = -V cos theta (inextensible,
    unshearable); with finite EA and GA it is Reissner's planar rod, the continuum model
    that PCS and PyElastica discretize. Solved by scipy.integrate.solve_bvp with
    continuation in the load from the straight rod. State: (theta, theta', x, y).

    Parameters
    ----------
    L, EI : float
        Length (m) and bending stiffness (N m^2).
    P, w : float
        Tip force (N) and load per length (N/m) along +y (mirror y for loads along -y).
    EA, GA : float, optional
        Axial and shear stiffness (N); infinite by default.
    n : int
        Number of output points (and of initial mesh nodes).
    tol : float
        solve_bvp tolerance.

    Returns
    -------
    Elastica
        ``x, y, s, tip, theta``.

    Examples
    --------
    >>> tip = reissner_cantilever(1.0, 1.0, P=1e-4).tip
    >>> bool(abs(tip[1] - 1e-4 / 3) < 1e-8)
    True
    """
    s = np.linspace(0.0, L, n)
    # straight rod as the first guess; the continuation carries the shape along
    guess = np.zeros((4, n))
    guess[2] = s

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    sol = None
    steps = _continuation_steps((abs(P) * L**2 + abs(w) * L**3) / EI)
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:

        def rhs(si, z, lam=lam):
            V = lam * (P + w * (L - si))
            c, sn = np.cos(z[0]), np.sin(z[0])
            eps, gam = V * sn / EA, V * c / GA
            dx = (1.0 + eps) * c - gam * sn
            dy = (1.0 + eps) * sn + gam * c
            return np.vstack([z[1], -V * dx / EI, dx, dy])

        sol = solve_bvp(rhs, bc, s, guess, tol=tol, max_nodes=200_000)
        if not sol.success:
            raise RuntimeError(f"solve_bvp failed at load fraction {lam:.3f}: {sol.message}")
        guess = sol.sol(s)
    z = sol.sol(s)
    return Elastica(x=z[2], y=z[3], s=s, tip=np.array([z[2, -1], z[3, -1]]), theta=z[0])


def elastica_tip_load(L, EI, P, n=401, tol=1e-9):
    """Planar elastica of a cantilever under a dead tip force P along +y.

    Solves EI theta'' = -P cos(theta), theta(0) = 0, theta'(L) = 0,
    x' = cos(theta), y' = sin(theta), x(0) = y(0) = 0 (inextensible, unshearable):
    :func:`reissner_cantilever` with EA = GA = inf and no distributed load.

    Parameters
    ----------
    L : float
        Length (m).
    EI : float
        Bending stiffness (N m^2).
    P : float
        Tip force along +y (N); its direction does not follow the rod (dead load).
    n : int
        Number of output points (and of initial mesh nodes).
    tol : float
        solve_bvp tolerance.

    Returns
    -------
    Elastica
        ``x, y, s, tip, theta``; for P L^2/EI = 1 the tip is
        (0.94357 L, 0.30172 L) (Bisshopp and Drucker, Q. Appl. Math. 1945).
    """
    return reissner_cantilever(L, EI, P=P, n=n, tol=tol)


def elastica_tip_load_shooting(L, EI, P):
    """Tip (x, y) of the tip-loaded elastica by shooting on theta'(0).

    Independent of :func:`elastica_tip_load`: integrates the initial-value problem
    from the clamp with solve_ivp (rtol 1e-12) and finds theta'(0) such that
    theta'(L) = 0 with brentq. The root is bracketed in [0, P L / EI] since the
    clamp curvature is at most the linear value P L / EI (the moment arm shrinks as
    the rod bends). Valid for tip angles below pi/2, which holds for any P > 0.
    """

    def end_state(kappa0):
        def rhs(_s, z):
            return [z[1], -P * np.cos(z[0]) / EI, np.cos(z[0]), np.sin(z[0])]

        out = solve_ivp(rhs, (0.0, L), [0.0, kappa0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        return out.y[:, -1]

    kappa_linear = P * L / EI
    kappa0 = brentq(lambda k: end_state(k)[1], 1e-6 * kappa_linear, kappa_linear, xtol=1e-15)
    z = end_state(kappa0)
    return np.array([z[2], z[3]])


def elastica_tip_load_elliptic(L, EI, P):
    """Tip (x, y) of the tip-loaded elastica from the elliptic-integral solution.

    With alpha^2 = P/EI and tip angle theta_L, the first integral gives
    EI theta'^2 / 2 = P (sin theta_L - sin theta). The substitution
    1 + sin theta = 2 k^2 sin^2 phi, k^2 = (1 + sin theta_L)/2, turns it into
        alpha L = K(k) - F(phi1, k),                  sin phi1 = 1 / (sqrt(2) k),
        alpha y = alpha L - 2 (E(k) - E(phi1, k)),
        alpha x = sqrt(2 sin theta_L),
    with F, E the incomplete elliptic integrals of the first and second kind
    (scipy parameter m = k^2). theta_L is found from the first line by brentq.
    """
    alpha = np.sqrt(P / EI)

    def parts(theta_tip):
        m = (1.0 + np.sin(theta_tip)) / 2.0
        phi1 = np.arcsin(1.0 / np.sqrt(2.0 * m))
        return m, phi1, ellipkinc(np.pi / 2, m) - ellipkinc(phi1, m)

    theta_tip = brentq(lambda t: parts(t)[2] - alpha * L, 1e-12, np.pi / 2 - 1e-12, xtol=1e-15)
    m, phi1, _ = parts(theta_tip)
    y = L - 2.0 * (ellipeinc(np.pi / 2, m) - ellipeinc(phi1, m)) / alpha
    x = np.sqrt(2.0 * np.sin(theta_tip)) / alpha
    return np.array([x, y])


def elastica_distributed_load(L, EI, w, n=401, tol=1e-9):
    """Planar elastica of a cantilever under a uniform dead load w (N/m) along +y.

    The section at s carries the shear force w (L - s) of the part beyond it, so
    EI theta'' = -w (L - s) cos(theta), theta(0) = 0, theta'(L) = 0, with
    x' = cos(theta), y' = sin(theta). Own weight of a rod with gravity along -y is
    the mirror image (y -> -y) with w = rho A |g|. Small loads give the classical
    w L^4 / (8 EI).

    Returns
    -------
    Elastica
        ``x, y, s, tip, theta``.
    """
    return reissner_cantilever(L, EI, w=w, n=n, tol=tol)


def euler_bernoulli_tip_deflection(P, L, EI):
    """Linear Euler-Bernoulli tip deflection of a cantilever under a tip force: P L^3/(3 EI)."""
    return P * L**3 / (3.0 * EI)


def circular_arc_tip(L, kappa):
    """Tip of a circular arc of curvature kappa and length L starting along +x at the origin.

    This is the exact shape of a cantilever under a pure tip moment m_z (kappa = m_z/EI),
    inextensible or not (a pure moment causes no stretch or shear):
    (sin(kappa L)/kappa, (1 - cos(kappa L))/kappa); straight rod for kappa = 0.
    Evaluated as (L sinc, 2 sin^2(kappa L/2)/kappa) to avoid cancellation at small kappa.
    """
    S, C = _arc_integrals(kappa, L)
    return np.array([S, C])


def cantilever_beta_L(count):
    """First ``count`` roots of cos(z) cosh(z) = -1 (clamped-free Euler-Bernoulli beam).

    Written as cos(z) + 1/cosh(z) = 0 to avoid overflow; the k-th root lies in
    [(k - 1) pi, k pi] (the function is +-1 + small at multiples of pi, alternating).
    Gives 1.87510, 4.69409, 7.85476, 10.99554, ...
    """

    def f(z):
        return np.cos(z) + 1.0 / np.cosh(z)

    return np.array(
        [brentq(f, (k - 1) * np.pi, k * np.pi, xtol=1e-15) for k in range(1, count + 1)]
    )


def cantilever_bending_frequencies(L, EI, rho_A, count):
    """Euler-Bernoulli cantilever bending frequencies (Hz), ascending.

    f_k = (beta_k L)^2 / (2 pi L^2) * sqrt(EI / (rho A)), beta_k L the roots of
    cos(beta L) cosh(beta L) = -1 (no shear deformation, no rotary inertia).
    """
    return cantilever_beta_L(count) ** 2 / (2.0 * np.pi * L**2) * np.sqrt(EI / rho_A)


# ---------------------------------------------------------------------------
# Discretization-exact references for piecewise-constant strain
# ---------------------------------------------------------------------------


def timoshenko_pcs_linear_tip_deflection(P, section_lengths, EI, GA):
    """Small-load tip deflection that a PCS cantilever with these sections must give.

    Derivation. In PCS the strain of section i is constant, and the principle of
    virtual work with a piecewise-constant strain variation gives, per section,
        l_i Sigma (xi_i - xi_0) = integral over section i of Lambda(X) dX,
    Lambda(X) the internal wrench (body frame) carried by the cross-section at X,
    i.e. the strain of a section is Sigma^-1 times the section average of the
    internal wrench. For a small dead tip force P along +y on the straight rod,
    Lambda(X) = (m_z, f_y) = (P (L - X), P): the average of the linear moment is its
    midpoint value, so
        kappa_i = P (L - X_mid,i) / EI,       gamma_i = P / (G A),
    with no shear-correction factor (PCS's shear stiffness is G A). Linearised
    kinematics give y(L) = integral_0^L [(L - X) kappa(X) + gamma(X)] dX, and the
    integral of (L - X) over section i is l_i (L - X_mid,i), hence
        delta = (P / EI) sum_i l_i (L - X_mid,i)^2 + P L / (G A).
    This is the midpoint rule applied to the Euler-Bernoulli integral
    (P/EI) int_0^L (L - X)^2 dX = P L^3/(3 EI); for N equal sections the midpoint
    rule misses (h^2/24) int f'' = L^3/(12 N^2), a relative bending deficit of
    exactly 1/(4 N^2). Exact for PCS up to O(P^2) (geometric nonlinearity).
    """
    ell = np.asarray(section_lengths, dtype=float)
    L = ell.sum()
    x_mid = np.cumsum(ell) - ell / 2.0
    return P / EI * np.sum(ell * (L - x_mid) ** 2) + P * L / GA


class PlanarPCSStatics(NamedTuple):
    """Equilibrium of the planar PCS reference.

    Attributes
    ----------
    q : ndarray, shape (N, 3)
        Per-section strain deviations (kz, ex, ey), as in pcs-sym's planar modes.
    tip : ndarray, shape (2,)
        Tip position (m).
    residual : float
        Max norm of the scaled equilibrium residual.
    """

    q: np.ndarray
    tip: np.ndarray
    residual: float


def _arc_integrals(kappa, t):
    """S(t) = int_0^t cos(kappa u) du and C(t) = int_0^t sin(kappa u) du, safe at kappa = 0."""
    S = t * np.sinc(kappa * t / np.pi)
    C = t * (kappa * t / 2.0) * np.sinc(kappa * t / (2.0 * np.pi)) ** 2
    return S, C


def _section_poses(q, ell):
    """Angle and position at the start of every section and at the tip."""
    theta = np.zeros(len(ell) + 1)
    p = np.zeros((len(ell) + 1, 2))
    for i, (kz, ex, ey) in enumerate(q):
        theta[i + 1] = theta[i] + kz * ell[i]
        p[i + 1] = p[i] + _local_offset(theta[i], kz, ex, ey, ell[i])
    return theta, p


def _local_offset(theta0, kz, ex, ey, t):
    """Position increment along a constant-strain section after arc parameter t.

    p' = R(theta0 + kz u) (1 + ex, ey), so the increment is R(theta0) [[S, -C], [C, S]] v.
    """
    S, C = _arc_integrals(kz, t)
    dx = S * (1.0 + ex) - C * ey
    dy = C * (1.0 + ex) + S * ey
    c, s = np.cos(theta0), np.sin(theta0)
    return np.stack([c * dx - s * dy, s * dx + c * dy], axis=-1)


def planar_pcs_statics(
    section_lengths,
    EI,
    EA,
    GA,
    tip_force=(0.0, 0.0),
    tip_moment=0.0,
    distributed_force=(0.0, 0.0),
    steps=4,
    quadrature_points=12,
):
    """Nonlinear equilibrium of a planar PCS cantilever, solved independently of pcs-sym.

    Model. Section i has constant strain (kz, 1 + ex, ey) in its body frame, so its
    centreline is p' = R(theta) (1 + ex, ey), theta' = kz (closed form, see
    :func:`_local_offset`). Strain energy sum_i l_i/2 (EI kz^2 + EA ex^2 + GA ey^2)
    (Sigma of docs/math.md restricted to the planar modes). Loads are dead (fixed in the
    world = base frame): a tip force and moment and a uniform force per unit length.

    Equilibrium. For a cantilever the internal wrench at X is statically determinate:
        n(X) = F_tip + f (L - X),
        m(X) = M_tip + (p(L) - p(X)) x F_tip + (int_X^L p ds - (L - X) p(X)) x f,
    and virtual work with piecewise-constant strain variations gives, per section,
        l_i diag(EI, EA, GA) q_i = int over section i of (m, R^T n)(X) dX
    (see :func:`timoshenko_pcs_linear_tip_deflection`). The integrals use
    ``quadrature_points`` Gauss-Legendre points per section (nested for int_X^L p),
    far more than the integrand's smoothness needs, and the nonlinear system is
    solved with scipy.optimize.root (MINPACK hybrd) under load continuation.

    Returns
    -------
    PlanarPCSStatics
        ``q`` (N, 3), ``tip`` (2,), ``residual``.
    """
    ell = np.asarray(section_lengths, dtype=float)
    N = len(ell)
    L = ell.sum()
    starts = np.concatenate([[0.0], np.cumsum(ell)[:-1]])
    stiffness = np.array([EI, EA, GA])
    F_tip = np.asarray(tip_force, dtype=float)
    f_dist = np.asarray(distributed_force, dtype=float)
    nodes, weights = np.polynomial.legendre.leggauss(quadrature_points)
    u01 = (nodes + 1.0) / 2.0  # nodes on [0, 1]
    w01 = weights / 2.0

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    def generalized_wrench(q, lam):
        theta_a, p_a = _section_poses(q, ell)
        p_tip = p_a[-1]
        kz, ex, ey = (q[:, j, None] for j in range(3))  # each (N, 1)
        th0 = theta_a[:-1, None]
        t = ell[:, None] * u01[None, :]  # (N, nq) Gauss points of every section
        X = starts[:, None] + t
        p_X = p_a[:-1, None, :] + _local_offset(th0, kz, ex, ey, t)  # (N, nq, 2)
        theta_X = th0 + kz * t
        # int_X^L p ds = (rest of the own section, Gauss points mapped onto [t_k, l_i])
        #              + (all distal sections)
        tau = t[:, :, None] + (ell[:, None] - t)[:, :, None] * u01[None, None, :]
        p_tau = p_a[:-1, None, None, :] + _local_offset(
            th0[:, :, None], kz[:, :, None], ex[:, :, None], ey[:, :, None], tau
        )  # (N, nq, nq, 2)
        int_rest = (ell[:, None] - t)[:, :, None] * np.einsum("j,ikjd->ikd", w01, p_tau)
        p_full = p_a[:-1, None, :] + _local_offset(th0, kz, ex, ey, ell[:, None] * u01)
        section_int = ell[:, None] * np.einsum("j,ijd->id", w01, p_full)  # (N, 2)
        distal_int = np.cumsum(section_int[::-1], axis=0)[::-1] - section_int
        int_p = int_rest + distal_int[:, None, :]
        n_world = lam * (F_tip + f_dist * (L - X)[:, :, None])
        m = lam * (
            tip_moment
            + cross(p_tip - p_X, F_tip)
            + cross(int_p - (L - X)[:, :, None] * p_X, f_dist)
        )
        c, s = np.cos(theta_X), np.sin(theta_X)
        n_body_x = c * n_world[..., 0] + s * n_world[..., 1]
        n_body_y = -s * n_world[..., 0] + c * n_world[..., 1]
        integrand = np.stack([m, n_body_x, n_body_y], axis=-1)  # (N, nq, 3)
        return ell[:, None] * np.einsum("j,ijc->ic", w01, integrand)

    def scaled_residual(qflat, lam):
        q = qflat.reshape(N, 3)
        return (q - generalized_wrench(q, lam) / (ell[:, None] * stiffness[None, :])).ravel()

    q = np.zeros(N * 3)
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
        sol = root(scaled_residual, q, args=(lam,), method="hybr", options={"xtol": 1e-14})
        q = sol.x
    residual = float(np.max(np.abs(scaled_residual(q, 1.0))))
    if residual > 1e-10:
        raise RuntimeError(f"planar_pcs_statics did not converge: residual {residual:.2e}")
    q = q.reshape(N, 3)
    _, p_a = _section_poses(q, ell)
    return PlanarPCSStatics(q=q, tip=p_a[-1], residual=residual)


def pcs_linear_bending_frequencies(section_lengths, EI, rho_A, count, GA=None, rho_I=0.0):
    """Bending frequencies (Hz) of a PCS cantilever linearised about the straight rod.

    Rayleigh-Ritz with the PCS trial space: per section a constant curvature kappa_i
    and (if ``GA`` is given) a constant shear strain gamma_i. Linearised about the
    straight rod, the rotation and transverse displacement are
        theta(X) = sum_i kappa_i a_i(X),
        y(X)     = sum_i kappa_i phi_i(X) + gamma_i a_i(X),
    with a_i(X) = clip(X - X_i, 0, l_i) and phi_i = int_0^X a_i
    (0 before the section, (X - X_i)^2/2 inside, l_i (X - X_mid,i) beyond it).
    Kinetic energy 1/2 int (rho A ydot^2 + rho I thetadot^2) dX (rho I = rotary
    inertia about z; 0 for Euler-Bernoulli), strain energy
    1/2 sum_i l_i (EI kappa_i^2 + GA gamma_i^2). The integrands are polynomials of
    degree <= 4 per section, integrated exactly with 4 Gauss points. The axial
    motion decouples at this order and is left out.

    With GA = None and rho_I = 0 this is the pure piecewise-constant-curvature
    Euler-Bernoulli discretisation; with GA = G A and rho_I = rho Iz it is exactly the
    planar PCS linearisation (M(0) from the body twist J q_dot, K = blockdiag(l_i Sigma)).
    """
    ell = np.asarray(section_lengths, dtype=float)
    N = len(ell)
    starts = np.concatenate([[0.0], np.cumsum(ell)[:-1]])
    mids = starts + ell / 2.0
    nodes, weights = np.polynomial.legendre.leggauss(4)
    X = np.concatenate([a + l * (nodes + 1) / 2 for a, l in zip(starts, ell, strict=True)])
    W = np.concatenate([l * weights / 2 for l in ell])
    rel = X[:, None] - starts[None, :]
    a = np.clip(rel, 0.0, ell[None, :])
    phi = np.where(
        rel <= 0.0,
        0.0,
        np.where(rel < ell[None, :], rel**2 / 2.0, ell[None, :] * (X[:, None] - mids[None, :])),
    )
    if GA is None:
        Y = phi
        Theta = a
        stiff = EI * ell
    else:
        Y = np.hstack([phi, a])
        Theta = np.hstack([a, np.zeros_like(a)])
        stiff = np.concatenate([EI * ell, GA * ell])
    M = rho_A * Y.T @ (W[:, None] * Y) + rho_I * Theta.T @ (W[:, None] * Theta)
    K = np.diag(stiff)
    omega2 = eigh(K, M, eigvals_only=True)
    if count > len(omega2):
        raise ValueError(f"count: at most {len(omega2)} modes for {N} sections, got {count}")
    return np.sqrt(omega2[:count]) / (2.0 * np.pi)
