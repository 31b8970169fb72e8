"""3-D rendering: the tube mesh follows the model's backbone, figures show the configuration."""

import json
import os

import numpy as np
import pytest
from matplotlib.image import imread

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.model import XI0
from pcs_sym.render import Tube, render


@pytest.fixture(scope="module")
def cable_arm():
    """Two planar sections, one cable, a tip load: every decoration is drawn."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": "planar", "radius": 0.02},
        actuators=[{"kind": "cable", "offset": [0, 0.01, 0], "until": 0.3}],
    )
    return pcs_sym.build_model(cfg)


def _random_q(model, seed=0, scale=0.5):
    return scale * np.random.default_rng(seed).standard_normal(model.n)


def test_centreline_is_the_backbone(rod3):
    """Rings sit on the model's backbone (its 8 points per section) and end at tip_pose."""
    q = _random_q(rod3, 1)
    mesh = Tube(rod3, per_section=16, points_around=12).mesh(q)
    lengths = np.asarray(rod3.config.rod.section_lengths)
    starts = np.cumsum(lengths) - lengths
    X_bb = np.unique(
        np.concatenate(
            [s + ell * np.linspace(0, 1, 9) for s, ell in zip(starts, lengths, strict=True)]
        )
    )
    idx = [int(np.argmin(np.abs(mesh.X - x))) for x in X_bb]
    assert np.max(np.abs(mesh.X[idx] - X_bb)) < 1e-15
    p_bb = np.asarray(rod3.backbone(q)).T
    assert np.max(np.abs(mesh.p_W[idx] - p_bb)) < 1e-12
    g_WT = np.asarray(rod3.tip_pose(q))
    assert np.max(np.abs(mesh.p_W[-1] - g_WT[:3, 3])) < 1e-12
    assert np.max(np.abs(mesh.R_W[-1] - g_WT[:3, :3])) < 1e-12


def test_rings_have_the_section_radius(rod3):
    """Every vertex is at distance r from its ring's centre, in the body y–z plane."""
    q = _random_q(rod3, 2)
    K = 10
    mesh = Tube(rod3, per_section=6, points_around=K).mesh(q)
    rings = mesh.points.reshape(len(mesh.X), K, 3)
    offsets = rings - mesh.p_W[:, None, :]
    r = np.linalg.norm(offsets, axis=2)
    assert np.max(np.abs(r - rod3.config.rod.radius)) < 1e-12
    normal = mesh.R_W[:, :, 0]  # body x: the cross-section's normal
    assert np.max(np.abs(np.einsum("pkj,pj->pk", offsets, normal))) < 1e-12
    assert np.max(np.abs(rings.mean(axis=1) - mesh.p_W)) < 1e-12
    assert mesh.triangles.max() == len(mesh.points) - 1
    assert mesh.triangles.shape == (2 * K * (len(mesh.X) - 1), 3)


def test_velocity_field_matches_finite_differences(rod3):
    """v_W = (∂p_W/∂q) q̇ against a central difference of the centreline along q̇."""
    q, dq = _random_q(rod3, 3), _random_q(rod3, 4)
    tube = Tube(rod3, per_section=4, points_around=6)
    h = 1e-6
    fd = (tube.mesh(q + h * dq).p_W - tube.mesh(q - h * dq).p_W) / (2 * h)
    assert np.max(np.abs(tube.mesh(q, dq).v_W - fd)) < 1e-7


def test_png_differs_between_configurations(cable_arm, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    render(cable_arm, cable_arm.zeros(), path=a, color="kz")
    q = np.array([4.0, 0.0, 0.0, -3.0, 0.0, 0.0])
    render(cable_arm, q, path=b, color="kz")
    assert a.stat().st_size > 10_000 and b.stat().st_size > 10_000
    A, B = imread(a), imread(b)
    assert A.shape == B.shape
    assert np.mean(np.any(np.abs(A - B) > 0.05, axis=2)) > 0.01  # > 1 % of the pixels change


def test_cli_render(tmp_path, capsys):
    q_file = tmp_path / "q.json"
    q_file.write_text(json.dumps([0.5] * 6))
    toml = tmp_path / "arm.toml"
    toml.write_text('[rod]\nsections = 2\nlength = 0.4\nstrain_modes = "planar"\n')
    out = tmp_path / "arm.png"
    argv = ["render", "--config", str(toml), "--q", str(q_file), "--out", str(out), "--json"]
    assert main([*argv, "--color", "curvature", "--view", "30", "20"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["figure"] == str(out) and out.stat().st_size > 10_000
    assert main([*argv, "--color", "nope"]) == 2
    assert "--color" in capsys.readouterr().err
    q_file.write_text(json.dumps([0.5] * 5))
    assert main(argv) == 2
    assert "expected shape (6,)" in capsys.readouterr().err


@pytest.fixture(scope="module")
def short_run(cable_arm):
    from pcs_sym.simulate import simulate

    traj = simulate(cable_arm, 0.2, dt_out=0.02, method="BDF")
    assert traj.success
    return traj


def test_vtk_round_trip(cable_arm, short_run, tmp_path):
    """Every .vtp reads back (vtk's reader) with the tube + centreline points and data."""
    import xml.etree.ElementTree as ET

    pytest.importorskip("vtkmodules")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from pcs_sym.render import export_vtk

    tube = Tube(cable_arm, per_section=5, points_around=7)
    pvd = export_vtk(short_run, cable_arm, tmp_path / "vtk", tube=tube)
    sets = ET.parse(pvd).getroot().find("Collection")
    times = [float(d.get("timestep")) for d in sets]
    assert np.allclose(times, short_run.t, rtol=0, atol=1e-15) and len(times) == len(short_run.t)
    k = len(times) - 1
    mesh = tube.mesh(short_run.q[k], short_run.dq[k])
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "vtk" / sets[k].get("file")))
    reader.Update()
    poly = reader.GetOutput()
    P, K = len(mesh.X), 7
    assert poly.GetNumberOfPoints() == P * K + P
    assert poly.GetNumberOfPolys() == 2 * K * (P - 1) and poly.GetNumberOfLines() == 1
    xyz = vtk_to_numpy(poly.GetPoints().GetData())
    assert np.array_equal(xyz[: P * K], mesh.points) and np.array_equal(xyz[P * K :], mesh.p_W)
    data = poly.GetPointData()
    strain = vtk_to_numpy(data.GetArray("strain"))
    velocity = vtk_to_numpy(data.GetArray("velocity"))
    assert np.array_equal(strain[P * K :], mesh.fields["strain"])
    assert np.array_equal(velocity[P * K :], mesh.v_W)
    assert np.array_equal(strain[: P * K : K], mesh.fields["strain"])  # first vertex of each ring
    # the strain of section i is ξ_i − ξ0 from the model, and the wrench its Σ-multiple
    xi = cable_arm.strains(short_run.q[k]) - XI0
    sec = vtk_to_numpy(data.GetArray("section")).astype(int) - 1
    assert np.allclose(strain, xi[sec], rtol=0, atol=1e-15)
    assert data.GetArray("internal_wrench").GetNumberOfComponents() == 6


def test_animation_gif(cable_arm, short_run, tmp_path):
    from PIL import Image

    from pcs_sym.render import animate

    path = animate(short_run, cable_arm, tmp_path / "a.gif", frames=4, progress=False)
    with Image.open(path) as im:
        assert im.n_frames == 4
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(3)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert np.mean(np.any(np.abs(first - last) > 10, axis=2)) > 0.001  # the arm moved
    with pytest.raises(ValueError, match="gif or .mp4"):
        animate(short_run, cable_arm, tmp_path / "a.avi", progress=False)


def test_cli_simulate_animate_and_vtk(tmp_path, capsys):
    pytest.importorskip("vtkmodules")
    toml = tmp_path / "arm.toml"
    toml.write_text('[rod]\nsections = 2\nlength = 0.4\nstrain_modes = "planar"\n')
    gif, vtk = tmp_path / "run.gif", tmp_path / "vtk"
    base = ["simulate", "--config", str(toml), "--controller", "none", "--time", "0.05"]
    argv = [*base, "--animate", str(gif), "--vtk", str(vtk), "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["animation"] == str(gif) and gif.stat().st_size > 1000
    assert result["vtk"] == str(vtk / "arm.pvd")
    assert len(list(vtk.glob("arm_*.vtp"))) == result["samples"] == 6
    assert main([*base, "--animate", str(tmp_path / "run.avi")]) == 2
    assert "--animate" in capsys.readouterr().err


def test_pyvista_backend(cable_arm, tmp_path):
    """The optional PyVista backend: a PNG whose pixels follow the configuration. The test
    extra installs pyvista, so under CI (``CI`` set) a missing one fails instead of skipping."""
    if os.environ.get("CI"):
        import pyvista  # noqa: F401
    else:
        pytest.importorskip("pyvista", reason="pyvista: install the test extra")
    from pcs_sym.render.pyvista_backend import render_pyvista

    tube = Tube(cable_arm, per_section=6, points_around=12)
    a = render_pyvista(cable_arm, None, path=tmp_path / "a.png", tube=tube, window_size=(320, 240))
    q = np.array([4.0, 0.0, 0.0, -3.0, 0.0, 0.0])
    b = render_pyvista(cable_arm, q, path=tmp_path / "b.png", tube=tube, window_size=(320, 240))
    A, B = imread(a), imread(b)
    assert A.shape[:2] == (240, 320) and A.shape == B.shape
    assert np.mean(np.any(np.abs(A - B) > 0.05, axis=2)) > 0.01


def test_internal_force_field_is_the_constitutive_law(planar2):
    """Stretch ε and bending κ in section 1 only: ‖f‖ = E A ε, ‖m‖ = E I κ there, 0 after."""
    rod = planar2.config.rod
    eps, kappa = 0.02, 1.5
    q = np.zeros(planar2.n)
    q[0], q[1] = kappa, eps  # planar: (kz, ex, ey) per section
    mesh = Tube(planar2, per_section=4, points_around=6).mesh(q)
    first = mesh.section == 0
    E, A, I = rod.youngs_modulus, np.pi * rod.radius**2, np.pi * rod.radius**4 / 4
    assert np.allclose(mesh.fields["internal_force"][first], E * A * eps, rtol=1e-12)
    assert np.allclose(mesh.fields["internal_moment"][first], E * I * kappa, rtol=1e-12)
    assert np.all(mesh.fields["internal_force"][~first] == 0)


def test_mp4_without_ffmpeg_is_one_clear_error(cable_arm, short_run, tmp_path, monkeypatch):
    import shutil

    from pcs_sym.render import animate

    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match="needs ffmpeg on PATH"):
        animate(short_run, cable_arm, tmp_path / "a.mp4", progress=False)
    assert not (tmp_path / "a.mp4").exists()


def test_obstacles_are_drawn(tmp_path):
    """A scene with a plane, a sphere and a capsule differs from the same arm without them,
    and each obstacle's surface grid lies on the obstacle (plane: n·(p − p0) = 0; sphere and
    capsule: distance radius from the centre or the axis)."""
    from pcs_sym.render.scene import obstacle_surfaces

    cfg = pcs_sym.load_config("examples/obstacles.toml")
    bare = pcs_sym.config_from_dict({"obstacles": []}, base=cfg)
    paths = []
    for name, c in (("with", cfg), ("bare", bare)):
        paths.append(tmp_path / f"{name}.png")
        render(pcs_sym.build_model(c), path=paths[-1])
    a, b = imread(paths[0]), imread(paths[1])
    assert a.shape == b.shape and np.mean(np.abs(a - b) > 1e-3) > 1e-3
    centre = np.array([0.25, 0.0, -0.05])
    for ob in cfg.obstacles:
        for grid in obstacle_surfaces(ob, centre, 0.3):
            pts = grid.reshape(3, -1).T
            if ob.kind == "plane":
                d = (pts - ob.point) @ np.asarray(ob.normal)
                np.testing.assert_allclose(d, 0.0, atol=1e-12)
            elif ob.kind == "sphere":
                d = np.linalg.norm(pts - ob.center, axis=1)
                np.testing.assert_allclose(d, ob.radius, rtol=1e-12)
            else:
                a_, b_ = np.asarray(ob.a), np.asarray(ob.b)
                t = np.clip((pts - a_) @ (b_ - a_) / np.dot(b_ - a_, b_ - a_), 0, 1)
                d = np.linalg.norm(pts - (a_ + t[:, None] * (b_ - a_)), axis=1)
                np.testing.assert_allclose(d, ob.radius, rtol=1e-12)


def test_tube_follows_taper_and_rectangle():
    """Ring radii follow a linear taper; a rectangular section's ring spans ±h/2 along body y
    and ±w/2 along body z (the outline at polar angles 0 and π/2)."""
    from pcs_sym.render.mesh import section_outline

    rod = {"sections": 2, "length": 0.4, "strain_modes": "planar", "radius": [0.03, 0.01]}
    cfg = pcs_sym.octopus_arm(rod=rod)
    for X in (0.0, 0.1, 0.25, 0.4):
        ring = section_outline(cfg.rod, X, 16, cfg)
        np.testing.assert_allclose(np.hypot(*ring.T), 0.03 + (0.01 - 0.03) * X / 0.4, rtol=1e-9)
    box = {"sections": 1, "length": 0.4, "strain_modes": "planar", "cross_section": "rectangle"}
    cfg = pcs_sym.octopus_arm(rod={**box, "width": 0.02, "height": 0.01})
    ring = section_outline(cfg.rod, 0.2, 16, cfg)
    np.testing.assert_allclose(ring[0], [0.005, 0.0], atol=1e-12)  # +y: h/2
    np.testing.assert_allclose(ring[4], [0.0, 0.01], atol=1e-12)  # +z: w/2


def _distance_to_surface(ob, p):
    """Signed distance (m) of points p (k, 3) from the obstacle's surface, written here."""
    if ob.kind == "plane":
        return (p - np.asarray(ob.point)) @ np.asarray(ob.normal)
    if ob.kind == "sphere":
        return np.linalg.norm(p - np.asarray(ob.center), axis=1) - ob.radius
    a, b = np.asarray(ob.a), np.asarray(ob.b)
    t = np.clip((p - a) @ (b - a) / np.dot(b - a, b - a), 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1) - ob.radius


def test_pyvista_draws_the_obstacles(tmp_path, pyvista_drawn):
    """``render_pyvista`` on examples/obstacles.toml hands the plotter a surface on each
    obstacle, the floor, the sphere and the capsule: all its points on the obstacle's
    surface (1e-9 m)."""
    from pcs_sym.render.pyvista_backend import render_pyvista

    cfg = pcs_sym.load_config("examples/obstacles.toml")
    render_pyvista(pcs_sym.build_model(cfg), path=tmp_path / "o.png", window_size=(320, 240))
    assert {ob.kind for ob in cfg.obstacles} == {"plane", "sphere", "capsule"}
    for ob in cfg.obstacles:
        surfaces = [p for p in pyvista_drawn if len(p) > 3]
        on = [p for p in surfaces if np.max(np.abs(_distance_to_surface(ob, p))) < 1e-9]
        assert on, ob.kind
