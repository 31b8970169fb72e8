"""``method="auto"``: the cost model's choice on a stiff and on a non-stiff rod.

The damped rod goes to BDF (an explicit method, dopri5 included, is held at the stability
limit), the undamped one to dopri5 once its library is cached (else CVODES Adams on the
cached loop); rk4 is estimated but never chosen (no error control).

Nothing is compiled here: the spectrum comes from central differences of the loop in the
VM (checked against the symbolic Jacobian), and ``simulate(method="auto")`` runs on an
empty cache, where building a compiled loop (≈ 27 s) costs more than the VM's run.
"""

from __future__ import annotations

import numpy as np
import pytest

from pcs_sym.bench.peers.pyelastica import _peer_rod_model
from pcs_sym.bench.rods import damped_rod
from pcs_sym.bench.settings import PeerRod
from pcs_sym.integrators import jacobian_vm, stability_limit
from pcs_sym.method_cost import choose_by_cost, spectrum_facts
from pcs_sym.simulate import closed_loop, simulate


@pytest.fixture(scope="module")
def stiff_loop():
    return closed_loop(damped_rod())


@pytest.fixture(scope="module")
def free_loop():
    return closed_loop(_peer_rod_model(PeerRod(), 2, 3))


def _choose(loop, T, rtol=1e-7, cached=True, embedded=False):
    x0 = np.zeros(loop.nx)
    lam = np.linalg.eigvals(jacobian_vm(loop, x0))
    return choose_by_cost(
        lam,
        T,
        rtol,
        loop.model.fd.n_instructions(),
        loop_cached=cached,
        rk_limit_s=stability_limit(lam)["dt_limit_s"],
        embedded_cached=embedded,
    )


@pytest.mark.parametrize("name", ["stiff_loop", "free_loop"])
def test_vm_jacobian_equals_the_symbolic_one(name, request):
    loop = request.getfixturevalue(name)
    x = 0.05 * np.random.default_rng(3).standard_normal(loop.nx)
    J = np.asarray(loop.jac(0.0, x))
    assert np.max(np.abs(jacobian_vm(loop, x) - J)) <= 1e-6 * np.max(np.abs(J))


def test_stiff_damped_rod_gets_bdf_or_the_vm(stiff_loop):
    lam = np.linalg.eigvals(jacobian_vm(stiff_loop, np.zeros(stiff_loop.nx)))
    s = spectrum_facts(lam, 3.0)
    assert s["zeta"] == pytest.approx(1.0) and s["rho_T"] > 1e5  # a damped fast mode
    best, why, costs = _choose(stiff_loop, 3.0)
    assert best.method == "bdf", why
    assert _choose(stiff_loop, 3.0, embedded=True)[0].method == "bdf"
    est = {c.method: c for c in costs}
    # dopri5 too: |λ|max h ≲ 1.1 over 3 s is 3.4e5 steps
    assert est["dopri5"].steps >= 3.0 * s["rho"] / 1.1 * 0.99
    assert not est["rk4"].available
    # an explicit method is held at the stability limit |λ|max h ≲ 2.8 for the whole run
    assert est["rk4"].steps >= 3.0 * s["rho"] / 2.785 * 0.99
    assert est["adams"].steps > 100 * est["bdf"].steps
    # nothing cached: a one-off run is faster in the VM than building the compiled loop
    assert _choose(stiff_loop, 3.0, cached=False)[0].method == "cvodes"


def test_undamped_rod_gets_dopri5_when_cached_else_adams(free_loop):
    lam = np.linalg.eigvals(jacobian_vm(free_loop, np.zeros(free_loop.nx)))
    s = spectrum_facts(lam, 0.5)
    assert abs(s["zeta"]) < 1e-6 and s["omega_persistent"] == pytest.approx(s["rho"])
    for rtol in (1e-3, 1e-7):
        best, why, _ = _choose(free_loop, 0.5, rtol, embedded=True)
        assert best.method == "dopri5" and "dopri5 cached" in why, why
        # its library not built yet: ≈ 11 s of compiling is more than Adams's whole run
        best, why, _ = _choose(free_loop, 0.5, rtol)
        assert best.method == "adams" and "dopri5 not cached" in why, why
    # RK4's step: its phase error bound ω T (h ω)⁴ / 120 = rtol, below its stability limit
    limit = stability_limit(lam)["dt_limit_s"]
    rk4 = {c.method: c for c in _choose(free_loop, 0.5)[2]}["rk4"]
    assert rk4.dt == pytest.approx((120e-7 / (s["rho"] * 0.5)) ** 0.25 / s["rho"])
    assert rk4.dt < 0.9 * limit


def test_auto_on_an_empty_cache_runs_the_vm(stiff_loop, tmp_path, monkeypatch):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    loop = closed_loop(stiff_loop.model)  # a fresh loop: nothing compiled in this process
    tr = simulate(loop, 0.2, method="auto", dt_out=0.05)
    assert tr.success and tr.extras["method_chosen"] == "cvodes"
    assert "not cached" in tr.extras["method_reason"]
    assert set(tr.extras["method_estimates_s"]) == {"cvodes", "adams", "bdf", "dopri5", "ros4"}
    ref = simulate(loop, 0.2, method="cvodes", dt_out=0.05)
    assert np.array_equal(tr.x, ref.x)  # the same integrator on the same loop
    assert not any(tmp_path.iterdir())  # nothing was built


def test_the_documented_spectra_and_steps(stiff_loop, free_loop):
    """docs/simulation.md, "Choosing the integrator": the bench rods' spectra (1 %) and the
    damped rod's VM BDF steps at rtol 1e-7 over 3 s (≈ 590, 5 %)."""
    stiff = spectrum_facts(np.linalg.eigvals(jacobian_vm(stiff_loop, np.zeros(12))), 3.0)
    assert stiff["rho"] == pytest.approx(1.26e5, rel=0.01)
    assert stiff["omega_persistent"] == pytest.approx(4.8, rel=0.01)
    costs = {c.method: c for c in _choose(stiff_loop, 3.0)[2]}
    assert costs["rk4"].steps == pytest.approx(1.5e5, rel=0.05)
    tr = simulate(stiff_loop, 3.0, method="cvodes", rtol=1e-7, atol=1e-9, dt_out=0.01)
    assert tr.success and tr.n_steps == pytest.approx(590, rel=0.05)
    four = closed_loop(_peer_rod_model(PeerRod(), 4, 3))
    free = spectrum_facts(np.linalg.eigvals(jacobian_vm(four, np.zeros(four.nx))), 0.2)
    assert free["rho"] == pytest.approx(4.7e3, rel=0.01) and abs(free["zeta"]) < 1e-6


def test_rk4_radius_bounds_behind_the_stability_shortcut():
    """stability_limit skips eigenvalues below |λ|max / 2: RK4's boundary radius over
    θ ∈ [π/2, π] stays within a factor 2 (2.61 … 2.97), and the limit is unchanged."""
    from pcs_sym.integrators import _rk4_radius

    r = np.array([_rk4_radius(t) for t in np.linspace(np.pi / 2, np.pi, 50)])
    assert 2.6 < r.min() and r.max() < 2.97 and r.max() < 2 * r.min()
    lam = np.array([-1e4, -2e3 + 4e3j, 6e3j, -30.0 + 1j])
    h = min(_rk4_radius(min(max(abs(np.angle(z)), np.pi / 2), np.pi)) / abs(z) for z in lam)
    assert stability_limit(lam)["dt_limit_s"] == pytest.approx(h, rel=1e-9)


def _modal(loop):
    from pcs_sym.method_cost import modal_amplitudes

    x0 = np.zeros(loop.nx)
    xdot0 = np.asarray(loop.f(0.0, x0)).ravel()
    return modal_amplitudes(jacobian_vm(loop, x0), x0, xdot0, loop.model.n)


def test_modal_amplitudes_of_a_linear_oscillator():
    """Two uncoupled oscillators q̈ = −ω² q + g from rest: each mode's amplitude in q is
    |g| / ω² (the static offset), over the scale max|q_eq|; with q̇0 it is √(δ² + (v/ω)²)."""
    from pcs_sym.method_cost import modal_amplitudes

    w = np.array([2.0, 30.0])
    g = np.array([4.0, 9.0])
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = -np.diag(w**2)
    x0 = np.zeros(4)
    xdot0 = np.concatenate([np.zeros(2), g])
    om, amp = modal_amplitudes(A, x0, xdot0, 2)
    order = np.argsort(om)
    assert np.allclose(om[order], w)
    static = g / w**2  # 1.0 and 0.01
    assert np.allclose(amp[order], static / static.max(), rtol=1e-12)
    x0[2:] = [0.0, 3.0]  # the fast mode also moving: amplitude √(0.01² + (3/30)²)
    om, amp = modal_amplitudes(A, x0, xdot0, 2)
    assert amp[np.argmax(om)] == pytest.approx(np.hypot(0.01, 0.1), rel=1e-12)


def test_ros4_is_costed_by_the_modes_that_move(free_loop):
    """docs/simulation.md, "`ros4` and the undamped rod": on the PyElastica bench rod the two
    fastest modes (the axial and shear ones) move by 5–7·10⁻⁵ of the deflection, on the
    bending-only 6-section rod the least-moving mode by 7·10⁻³ (5 %); with both libraries
    cached auto picks ros4 on the first at rtol 1e-3 and dopri5 on the second."""
    from pcs_sym.method_cost import ros4_steps

    four = closed_loop(_peer_rod_model(PeerRod(), 4, 3))
    w, a = _modal(four)
    fastest = a[np.argsort(w)[-2:]]
    assert np.all((5e-5 <= fastest) & (fastest <= 7e-5)), fastest
    six = closed_loop(_peer_rod_model(PeerRod(), 6, 3, ("kz",)))
    assert np.min(_modal(six)[1]) == pytest.approx(7.4e-3, rel=0.05)
    for loop, method in ((four, "ros4"), (six, "dopri5")):
        x0 = np.zeros(loop.nx)
        lam = np.linalg.eigvals(jacobian_vm(loop, x0))
        best, why, costs = choose_by_cost(
            lam,
            0.2,
            1e-3,
            loop.model.fd.n_instructions(),
            loop_cached=True,
            rk_limit_s=stability_limit(lam)["dt_limit_s"],
            embedded_cached=True,
            rosenbrock_cached=True,
            modal=_modal(loop),
        )
        assert best.method == method, why
    # not cached: its build outweighs the run, dopri5 (cached) stays
    best = _choose(four, 0.2, 1e-3, embedded=True)[0]
    assert best.method == "dopri5"
    # without modal facts every mode counts at |λ|max with amplitude 1: many more steps
    assert ros4_steps(None, 4.7e3, 0.2, 1e-3) > 10 * ros4_steps(_modal(four), 0.0, 0.2, 1e-3)
