"""``simulate(..., background_build=True)``: when ``auto`` answers in the VM because the
compiled loop is not cached, a forked process builds it; the next run finds it cached and
agrees with the VM's run (two integrators of the same loop, to their tolerances)."""

from __future__ import annotations

import os

import numpy as np

import pcs_sym
from pcs_sym.background_build import worth_building
from pcs_sym.integrators import loop_cached
from pcs_sym.method_cost import MethodCost
from pcs_sym.simulate import closed_loop, simulate

T = 0.3


def test_the_vm_answers_while_the_loop_is_built(tmp_path, monkeypatch):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": ["kz"]}))
    x0 = np.array([0.5, 0.0])
    first = simulate(model, T, x0, method="auto", background_build=True, dt_out=0.01)
    bg = first.extras["background_build"]
    assert first.success and first.extras["method_chosen"] == "cvodes" and bg is not None
    assert "once its" in bg["reason"] and not loop_cached(closed_loop(model))
    _, status = os.waitpid(bg["pid"], 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
    assert loop_cached(closed_loop(model))  # a fresh loop: found through the cache index
    second = simulate(model, T, x0, method="auto", background_build=True, dt_out=0.01)
    assert second.extras["method_chosen"] != "cvodes" and second.extras["cached"] is True
    assert second.extras["background_build"] is None
    scale = np.max(np.abs(first.q))
    assert np.max(np.abs(second.q - first.q)) <= 1e-4 * scale  # rtol 1e-7 each, 30 samples


def test_only_a_vm_answer_with_a_faster_compiled_candidate_builds():
    vm = MethodCost("cvodes", 0.0, 0.5, 100.0)
    bdf = MethodCost("bdf", 20.0, 0.01, 100.0)
    slow = MethodCost("bdf", 20.0, 0.9, 100.0)
    assert "bdf" in str(worth_building(vm, [vm, bdf], cached=False))
    assert worth_building(vm, [vm, bdf], cached=True) is None
    assert worth_building(bdf, [vm, bdf], cached=False) is None
    assert worth_building(vm, [vm, slow], cached=False) is None
