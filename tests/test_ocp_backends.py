"""The OCP back-end registry: a new back-end is one class and one registry entry.

A toy back-end, CasADi's SQP method (``sqpmethod``, exact Hessian by AD, qrqp for its QPs)
on the transcribed NLP through :class:`ocp.backend.NLPBackend`, is registered, then solved
through :class:`ocp.OCPSolver` like the built-in ones: its optimum is IPOPT's, a second
method's, to 1e-5 relative in the cost (each stops at its own tolerance; measured 1.3e-6).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import pytest

import ocp
import pcs_sym
from ocp.backend import NLPBackend
from ocp.backends import BACKENDS


class SqpBackend(NLPBackend):
    """CasADi's SQP method on the transcribed NLP, its QPs by qrqp."""

    name = "sqp"
    plugin = "sqpmethod"

    def nlp_options(self) -> dict[str, Any]:
        quiet = {"print_time": False, "print_header": False, "print_iteration": False}
        return {
            **quiet,
            "print_status": False,
            "qpsol": "qrqp",
            "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
            "max_iter": self.opts.max_iter,
            "tol_pr": self.opts.tol,
            "tol_du": self.opts.tol,
            "error_on_fail": False,
        }


@pytest.fixture(scope="module")
def smallest():
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar"},
        environment={"gravity": [0, 0, 0]},
        actuators=[{"kind": "cable", "offset": [0, -0.05, 0], "until": 0.8}],
    )
    model = pcs_sym.build_model(cfg)
    problem = ocp.declare_ocp(model, horizon=5, u_max=50.0, Q_q=1.0, R=1e-4)
    return ocp.transcribe(problem, "collocation"), model.zeros().repeat(2), problem.reference()


@pytest.mark.skipif(not ca.has_nlpsol("sqpmethod"), reason="this CasADi build has no sqpmethod")
def test_a_registered_backend_solves_like_the_built_in_ones(smallest, monkeypatch):
    tr, x0, ref = smallest
    monkeypatch.setitem(BACKENDS, "sqp", SqpBackend)
    assert "sqp" in ocp.available_solvers()
    sqp = ocp.OCPSolver(tr, "sqp").solve(x0, ref)
    ipopt = ocp.OCPSolver(tr, "ipopt").solve(x0, ref)
    assert sqp.success and ipopt.success, (sqp.status, ipopt.status)
    assert sqp.solver == "sqp" and sqp.iterations > 0
    assert abs(sqp.cost - ipopt.cost) <= 1e-5 * abs(ipopt.cost)
    assert sqp.nlp_violation < 1e-8
    assert np.max(np.abs(sqp.U - ipopt.U)) <= 1e-3 * tr.problem.u_max.max()


def test_an_unregistered_name_is_refused_with_the_registered_ones(smallest):
    tr, _, _ = smallest
    with pytest.raises(ValueError, match=r"solver: expected one of ipopt, fatrop, rti, got 'sqp'"):
        ocp.OCPSolver(tr, "sqp")


def test_the_built_in_backends_say_what_they_are():
    assert ocp.SOLVERS == ("ipopt", "fatrop", "rti")
    assert [BACKENDS[s].uses_qp for s in ocp.SOLVERS] == [False, False, True]
    assert BACKENDS["rti"].compile_by_default and not BACKENDS["ipopt"].compile_by_default
