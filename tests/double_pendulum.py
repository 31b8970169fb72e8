"""The compound double pendulum on two revolute joints (docs/bodies.md, joints) and its
textbook equations (Lagrange, absolute angles), shared by the joint and joint-motor tests."""

import numpy as np
import scipy.integrate

from pcs_sym.config import config_from_dict
from pcs_sym.simulate import simulate

#: joint frames whose x axis points down (world −y), z out of the plane
DOWN = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
G = 9.81
M1, M2, C1, C2, L1, I1, I2 = 1.0, 0.5, 0.2, 0.15, 0.4, 2e-4, 3e-4
#: a short [rod] hanging along gravity (only bending, so q = 0 stays its equilibrium)
HANGING_ROD = {
    "sections": 1,
    "length": 0.1,
    "radius": 0.005,
    "youngs_modulus": 1e6,
    "poisson_ratio": 0.45,
    "density": 1000.0,
    "shear_viscosity": 0.0,
    "strain_modes": ["kz"],
}


def inertia(I):
    return [[I, 0, 0], [0, I, 0], [0, 0, I]]


def robot(bodies, joints, rod=HANGING_ROD, base=None, actuators=()):
    return config_from_dict(
        {
            "rod": rod,
            "base": base or {"rotation": DOWN, "position": [0.5, 0, 0]},
            "environment": {"gravity": [0, -G, 0]},
            "loads": [],
            "actuators": list(actuators),
            "bodies": bodies,
            "joints": joints,
        }
    )


def pendulum(stiffness=0.0, damping=0.0, actuators=()):
    """Two rigid links on two revolute joints hung from the world beside the [rod]
    (``actuators``: motors on them, ``{"kind": "joint", "joint": "l1"}``)."""
    return robot(
        [
            {"name": "l1", "kind": "rigid", "mass": M1, "com": [C1, 0, 0], "inertia": inertia(I1)},
            {"name": "l2", "kind": "rigid", "mass": M2, "com": [C2, 0, 0], "inertia": inertia(I2)},
        ],
        [
            {"parent": "world", "child": "l1", "kind": "revolute", "rotation": DOWN},
            {
                "parent": "l1",
                "child": "l2",
                "kind": "revolute",
                "position": [L1, 0, 0],
                "axis": [0, 0, 1],
                "stiffness": stiffness,
                "damping": damping,
            },
        ],
        actuators=actuators,
    )


def textbook_mass(th1, th2):
    """The double pendulum's mass matrix in the absolute angles (θ1, θ2) from the vertical."""
    a12 = M2 * L1 * C2 * np.cos(th1 - th2)
    return np.array([[M1 * C1**2 + I1 + M2 * L1**2, a12], [a12, M2 * C2**2 + I2]])


def textbook_rhs(t, x, torque=None):
    """Lagrange's equations of the compound double pendulum (absolute angles); ``torque(t)``
    gives the motors' (τ1, τ2) (world on link 1, link 1 on link 2), whose virtual work
    τ1 δθ1 + τ2 (δθ2 − δθ1) makes the generalized forces (τ1 − τ2, τ2)."""
    th1, th2, w1, w2 = x
    s = np.sin(th1 - th2)
    tau1, tau2 = (0.0, 0.0) if torque is None else torque(t)
    rhs = np.array(
        [
            -M2 * L1 * C2 * s * w2**2 - (M1 * C1 + M2 * L1) * G * np.sin(th1) + tau1 - tau2,
            M2 * L1 * C2 * s * w1**2 - M2 * G * C2 * np.sin(th2) + tau2,
        ]
    )
    return np.concatenate([[w1, w2], np.linalg.solve(textbook_mass(th1, th2), rhs)])


#: The double pendulum's start: q = (κ_rod, θ1, φ2), from rest.
X0_PENDULUM = np.concatenate([[0.0, 0.6, -0.4], np.zeros(3)])


def swing(model, T, method, rtol, atol, controller=None, torque=None):
    """The pendulum's run from X0_PENDULUM and the textbook angles (θ1, θ2) at its samples
    (solve_ivp of the textbook equations, DOP853 at rtol 1e-12); ``controller`` drives the
    model's motors and ``torque(t)`` the textbook's (the same (τ1, τ2))."""
    traj = simulate(
        model,
        T,
        X0_PENDULUM,
        controller=controller,
        method=method,
        rtol=rtol,
        atol=atol,
        dt_out=0.05,
    )
    assert traj.success
    ref = scipy.integrate.solve_ivp(
        lambda t, x: textbook_rhs(t, x, torque),
        (0.0, T),
        [0.6, 0.2, 0.0, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        t_eval=traj.t,
    )
    return traj, ref.y[0], ref.y[1]
