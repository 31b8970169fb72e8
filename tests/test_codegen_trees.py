"""Generated C on trees: the compiled library equals the symbolic Functions on joints
(`examples/hybrid_arm.toml`: a revolute joint, rigid bodies, a rod body) and on a tree of
rods (`examples/y_branch.toml`), at seeded random states, to 1e-10 relative."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import pcs_sym
from pcs_sym.codegen import compile_model, verify
from pcs_sym.config import load_config

from .test_codegen import rel

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("pcs_sym_cache_trees")


@pytest.mark.slow
@pytest.mark.parametrize("example", ["hybrid_arm", "y_branch"])
def test_compiled_library_equals_the_symbolic_functions_on_a_tree(example, cache):
    model = pcs_sym.build_model(load_config(EXAMPLES / f"{example}.toml"))
    assert model.model.is_tree
    cm = compile_model(model, cache=cache)
    report = verify(cm, samples=3, seed=2)
    assert {"M", "C", "N", "G", "fd", "id", "jac_fd", "K", "V"} <= set(report["functions"])
    for name, r in report["functions"].items():
        assert r["max_rel_error"] <= 1e-10, (name, r)
        if "model_max_rel_error" in r:
            assert r["model_max_rel_error"] <= 1e-10, (name, r)
    # by hand at random states (joint angles up to ±1 rad, strains ±0.3), u = 0 and random
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = rng.uniform(-1.0, 1.0, model.n) * 0.3
        for jt in model.model.joints:  # a joint's angle over a wider range
            q[model.basis.slices[jt.section]] = rng.uniform(-1.0, 1.0, len(jt.modes))
        dq, u = rng.normal(size=model.n), rng.normal(size=model.n_u)
        assert rel(cm.M(q), model.M(q)) <= 1e-10
        assert rel(cm.C(q, dq), model.C(q, dq)) <= 1e-10
        assert rel(cm.N(q), model.N(q)) <= 1e-10
        assert rel(cm.G(q), model.G(q)) <= 1e-10
        assert rel(cm.fd(q, dq, u), model.fd(q, dq, u)) <= 1e-10
