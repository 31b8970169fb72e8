"""The algorithms of the PCS dynamics, one per module, each reading only a resolved Model.

Every algorithm takes a :class:`pcs_sym.model.Model` and SX, MX or numeric arguments:
with SX the per-section kernels are inlined (the flat SX Functions of
:func:`pcs_sym.build_model`), with MX they stay calls (the generated C of
:mod:`pcs_sym.codegen`): both come from the same code.

- :mod:`.kinematics`: g, J, J̇ along the rod, section-local kinematics;
- :mod:`.kernels`: the per-section SX kernels; :mod:`.sweeps`: the passes over sections;
- :mod:`.rnea`: τ (inverse dynamics), C q̇, G, the forward-dynamics terms;
- :mod:`.crba`: M, N; :mod:`.coriolis`: C̄, C₁+C₂, Christoffel, Ṁ;
- :mod:`.drag`: 𝒟(η) (the one drag law); :mod:`.dissipation`: D;
- :mod:`.elastic`: K, V; :mod:`.loads`: F; :mod:`.actuation`: B(q);
- :mod:`.regressor`: Y (recursive), Y_r; :mod:`.energy`: the energies.
"""
