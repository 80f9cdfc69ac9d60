"""Verification of the layered road FE model (hbr.pavement) against independent oracles.

Oracles: 1D wave/consolidation theory of a laterally confined column (exact for linear fields), its
natural frequencies V/4H, Boussinesq's half-space under a uniform circular load, mesh convergence with
an observed order (Richardson), Rayleigh's definition, the geostatic stress state, scipy's SuperLU.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from hbr.constants import GRAVITY
from hbr.pavement import Layer, MeshSpec, Pavement, WheelLoad, friction_to_shear_stiffness

SOIL = Layer(6.0, 40e6, 0.4, 1900.0, 0.05, "soil")


def constrained_modulus(la: Layer) -> float:
    return la.E * (1 - la.nu) / ((1 + la.nu) * (1 - 2 * la.nu))


def column(layers, n_per_layer):
    pav = Pavement(tuple(layers), length=1.0, width=1.0)
    return pav, MeshSpec(dx=1.0, dy=1.0, nz=tuple(n_per_layer))


def refine(lines, k):
    out = [lines[0]]
    for a, b in zip(lines[:-1], lines[1:], strict=True):
        out += [a + (b - a) * (i + 1) / k for i in range(k)]
    return tuple(out)


def graded(fine, n_fine, extent, ratio):
    x = list(np.arange(n_fine + 1) * fine)
    h = fine
    while x[-1] < extent - 1e-12:
        h *= ratio
        x.append(min(x[-1] + h, extent))
    return tuple(x)


# -- data and bad input ------------------------------------------------------------------------------


def test_table2_matches_reference():
    p = Pavement.wang2020()
    ref = Path(__file__).resolve().parents[2] / "shared" / "reference" / "paper_tables.json"
    if ref.exists():
        rows = json.loads(ref.read_text())["table2_pavement_layers"]
    else:  # outside the development tree: the values as printed in the paper
        rows = [
            {"thickness_m": t, "E_MPa": e}
            for t, e in ((0.1, 1400), (0.1, 1200), (0.2, 1000), (0.2, 900), (5.4, 40))
        ]
    assert len(p.layers) == len(rows) == 5
    for la, r in zip(p.layers, rows, strict=True):
        assert la.thickness == r["thickness_m"] and la.E == r["E_MPa"] * 1e6
        if "poisson" in r:
            assert (la.nu, la.rho, la.zeta) == (r["poisson"], r["density_kg_m3"], r["damping_ratio"])
    assert (p.length, p.width, p.depth) == (100.0, 22.5, pytest.approx(6.0))
    assert len(p.lanes) == 6 and all(0 < y < 22.5 for y in p.wheel_tracks)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"thickness": 0.0}, "thickness"),
        ({"thickness": -1.0}, "thickness"),
        ({"E": 0.0}, "E"),
        ({"E": -5e6}, "E"),
        ({"nu": 0.5}, "nu"),
        ({"nu": 0.7}, "nu"),
        ({"nu": -1.0}, "nu"),
        ({"rho": 0.0}, "rho"),
        ({"zeta": 1.0}, "zeta"),
        ({"zeta": -0.1}, "zeta"),
    ],
)
def test_layer_rejects_bad_values(kwargs, name):
    args = {"thickness": 0.1, "E": 1e9, "nu": 0.25, "rho": 2400.0, "zeta": 0.05} | kwargs
    with pytest.raises(ValueError, match=rf"^{name} must be .*, got {kwargs[name]!r}$"):
        Layer(**args)
    with pytest.raises(ValueError, match=rf"^{name} of layer 'base' must be"):
        Layer(**args, name="base")


def test_bad_geometry_and_mesh_are_refused_before_work():
    p = Pavement.wang2020()
    with pytest.raises(ValueError, match="wheel_tracks"):
        Pavement(p.layers, wheel_tracks=(30.0,))
    with pytest.raises(ValueError, match="wheel_tracks"):
        Pavement(p.layers, wheel_tracks=(-0.5,))
    with pytest.raises(ValueError, match="dx=0.3 does not divide length=100"):
        p.build(mesh=MeshSpec(dx=0.3, dy=2.5))
    with pytest.raises(ValueError, match="dy=30"):
        p.build(mesh=MeshSpec(dx=5.0, dy=30.0))
    with pytest.raises(ValueError, match="nz="):
        p.build(mesh=MeshSpec(nz=(1, 1)))
    with pytest.raises(
        ValueError, match=r"^mesh must be a preset name \('coarse', .* or a MeshSpec, got 'fine'"
    ):
        p.build(mesh="fine")
    with pytest.raises(ValueError, match=r"^soil_grading must be a finite cell-growth ratio >= 1, got 0.5"):
        p.build(mesh=MeshSpec(soil_grading=0.5))
    with pytest.raises(ValueError, match="bonding"):
        Pavement(p.layers, bonding=(0.0,))
    with pytest.raises(
        ValueError, match=r"^mu must be an interlayer friction coefficient in \[0, 1\], got 1.5"
    ):
        friction_to_shear_stiffness(1.5)
    with pytest.raises(ValueError, match="element"):
        p.build(element="tet4")
    with pytest.raises(MemoryError, match=r"GB.*available"):
        p.build("hex20", MeshSpec(dx=0.01, dy=0.01))


def test_presets_match_the_paper_and_design_counts():
    p = Pavement.wang2020(friction=None)
    assert MeshSpec.preset("paper", p).counts(p) == (200, 45, 18)
    import hbr._core as core

    assert core.fe_memory_estimate("hex8", 200, 45, 18, 0)[0] == 175_674
    m = p.build("hex8", "default")
    # 100 x 30 x 12 hex8: the DESIGN.md mesh with 109 548 free DOFs; node lines on the wheel tracks
    assert m.n_free == 109_548
    for y in p.wheel_tracks:
        assert np.min(np.abs(m.y_lines - y)) < 1e-12
    s = m.surface_nodes()
    assert np.all(m.nodes[s, 2] == 0.0) and len(s) == 101 * 31


# -- element/assembly sanity at the Python level -----------------------------------------------------


@pytest.mark.parametrize("element", ["hex8", "hex20"])
def test_matrices_symmetric_mass_total_and_rayleigh(element):
    p = Pavement.wang2020(friction=0.5)
    m = p.build(element, "coarse")
    k, mm, c = m.stiffness(), m.mass(), m.damping()
    assert abs(k - k.T).max() <= 1e-12 * abs(k).max()
    # rigid vertical translation of every free z DOF: u^T M u is the mass above the fixed bottom plane
    # plus its consistent share; instead check the whole model with a free bottom
    mf = p.build(
        element, "coarse", constraints={"bottom": "", "xmin": "", "xmax": "", "ymin": "", "ymax": ""}
    )
    ones = np.zeros(mf.n_free)
    ones[mf.dof_map[:, 2]] = 1.0
    total = sum(la.thickness * la.rho for la in p.layers) * p.length * p.width
    assert ones @ (mf.mass() @ ones) == pytest.approx(total, rel=1e-12)
    assert np.abs(mf.stiffness() @ ones).max() <= 1e-9 * abs(mf.stiffness()).max()
    # Rayleigh per layer: on the one-layer column C = a0 M + a1 K exactly, zeta hit at f1 and f2
    pav, spec = column([SOIL], [4])
    col = pav.build(element, spec)
    f1, f2 = col.rayleigh_frequencies
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    a0, a1 = 2 * SOIL.zeta * w1 * w2 / (w1 + w2), 2 * SOIL.zeta / (w1 + w2)
    diff = col.damping() - a0 * col.mass() - a1 * col.stiffness()
    assert abs(diff).max() <= 1e-12 * abs(col.damping()).max()
    assert f1 == pytest.approx(SOIL.wave_speeds[1] / (4 * SOIL.thickness))
    assert c.shape == k.shape == mm.shape == (m.n_free, m.n_free)


# -- laterally confined soil column ------------------------------------------------------------------


@pytest.mark.parametrize("element", ["hex8", "hex20"])
def test_column_static_settlement_and_strains_exact(element):
    """Uniform pressure on a laterally confined column: settlement sum(q h_i / M_i), strain -q/M_i."""
    layers = Pavement.wang2020().layers
    pav, spec = column(layers, [1, 1, 2, 2, 6])
    m = pav.build(element, spec)
    q = 700e3
    sol = m.static_deflection(WheelLoad(0.5, 0.5, q * 1.0, length=1.0, width=1.0))
    exact = sum(q * la.thickness / constrained_modulus(la) for la in layers)
    w = -sol.deflection(0.5, 0.5)[0]
    assert w == pytest.approx(exact, rel=1e-10)
    # independent solver (SuperLU) gives the same displacements
    u_lu = sla.spsolve(m.stiffness(), sol.load)
    assert np.max(np.abs(u_lu - sol.u)) <= 1e-10 * np.max(np.abs(sol.u))
    d = m.design_strains(sol, 0.5, 0.5)
    assert d["compressive_top_subgrade"] == pytest.approx(q / constrained_modulus(layers[-1]), rel=1e-9)
    for la in layers[:-1]:
        assert abs(d[f"tensile_bottom_{la.name}"]) < 1e-9 * q / constrained_modulus(la)
    e = m.evaluate(sol.u, [[0.3, 0.7, -0.05]], 0)
    assert e["strain"][0, 2] == pytest.approx(-q / constrained_modulus(layers[0]), rel=1e-9)
    assert e["stress"][0, 2] == pytest.approx(-q, rel=1e-9)


@pytest.mark.parametrize(("element", "n"), [("hex8", 40), ("hex20", 12)])
def test_column_natural_frequencies(element, n):
    """First compression mode Vp/4H and shear mode Vs/4H (and the second, 3V/4H) of a soil column."""
    pav, spec = column([SOIL], [n])
    vp, vs = SOIL.wave_speeds
    h = SOIL.thickness
    comp = pav.build(element, spec)  # paper BCs on a 1 x 1 column: only u_z is free
    shear = pav.build(element, spec, constraints={"xmin": "yz", "xmax": "yz", "ymin": "yz", "ymax": "yz"})
    for model, v in ((comp, vp), (shear, vs)):
        w2 = sla.eigsh(model.stiffness(), k=2, M=model.mass(), sigma=0.0, return_eigenvectors=False)
        f = np.sort(np.sqrt(w2)) / (2 * math.pi)
        assert f[0] == pytest.approx(v / (4 * h), rel=2e-3)
        assert f[1] == pytest.approx(3 * v / (4 * h), rel=5e-3)


# -- Boussinesq --------------------------------------------------------------------------------------


@pytest.mark.slow
def test_half_space_circular_load_boussinesq():
    """Quarter model (symmetry rollers at x = 0, y = 0) of a 30a x 30a x 30a block under a uniform
    circular load of radius a. Half-space: w0 = 2 (1 - nu^2) q a / E. The rigid base at H = 30a removes
    about the half-space settlement of depth H, w(H) = (1+nu) q a / E [a/R + (1-2nu)(R-H)/a], R = sqrt(a²+H²)
    (2.9 % of w0 here): the FE value must be within 4 % of w0 and within 1 % of w0 - w(H)."""
    a, q, e, nu = 0.5, 1e5, 100e6, 0.3
    ext = 30 * a
    lines = graded(a / 8, 12, ext, 1.3)
    pav = Pavement((Layer(ext, e, nu, 2000.0, name="halfspace"),), length=ext, width=ext)
    m = pav.build("hex8", MeshSpec(x_lines=lines, y_lines=lines, nz=(len(lines) - 1,), soil_grading=1.16))
    f = m.load_vector(WheelLoad(0.0, 0.0, q * math.pi * a * a, radius=a))
    assert -4 * f.sum() == pytest.approx(q * math.pi * a * a, rel=1e-4)  # quarter of the load is on the model
    u = m.solve(f)
    w = -m.evaluate(u, [[0.0, 0.0, 0.0]])["u"][0, 2]
    w0 = 2 * (1 - nu**2) * q * a / e
    r = math.hypot(a, ext)
    w_h = (1 + nu) * q * a / e * (a / r + (1 - 2 * nu) * (r - ext) / a)
    assert abs(w / w0 - 1) < 0.04
    assert abs(w / (w0 - w_h) - 1) < 0.01


# -- layered pavement: convergence, bonding ----------------------------------------------------------

QUARTER = (0.0, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 6.0)


def quarter_model(k, element="hex8", bonding=None):
    base = Pavement.wang2020(friction=None)
    pav = Pavement(base.layers, length=6.0, width=6.0, bonding=bonding)
    spec = MeshSpec(
        x_lines=refine(QUARTER, k),
        y_lines=refine(QUARTER, k),
        nz=(k, k, k, k, 5 * k),
        soil_grading=1.5 ** (1 / k),
    )
    return pav.build(element, spec)


WHEEL = WheelLoad(0.0, 0.0, 25e3, length=0.2, width=0.2)  # 625 kPa on 0.2 m x 0.2 m, quarter on the model


@pytest.mark.slow
def test_wheel_deflection_converges_with_observed_order():
    """Nested meshes h, h/2, h/4 (hex8): monotone convergence, observed order p from Richardson,
    extrapolated value within 1.5 % of the hex20 solution on the h/2 mesh (an independent element)."""
    w = [-quarter_model(k).static_deflection(WHEEL).deflection(0, 0)[0] for k in (1, 2, 4)]
    assert w[0] < w[1] < w[2]
    p = math.log2((w[1] - w[0]) / (w[2] - w[1]))
    assert 1.0 < p < 3.0, p
    w_ext = w[2] + (w[2] - w[1]) / (2**p - 1)
    w20 = -quarter_model(2, "hex20").static_deflection(WHEEL).deflection(0, 0)[0]
    assert abs(w_ext / w20 - 1) < 0.015, (w, p, w_ext, w20)
    assert w[2] < w20 < w_ext * 1.005  # hex8 converges from the stiff side


def test_bonding_trend_full_equals_monolithic_and_slip():
    models = {}
    for label, bonding in (
        ("none", ("none",) * 4),
        ("mu=0.1", (friction_to_shear_stiffness(0.1),) * 4),
        ("mu=0.5", (friction_to_shear_stiffness(0.5),) * 4),
        ("mu=0.9", (friction_to_shear_stiffness(0.9),) * 4),
        ("stiff", (1e18,) * 4),
        ("full", ("full",) * 4),
    ):
        models[label] = quarter_model(1, bonding=bonding)
    sols = {k: m.static_deflection(WHEEL) for k, m in models.items()}
    w = {k: -s.deflection(0, 0)[0] for k, s in sols.items()}
    assert w["none"] > w["mu=0.1"] > w["mu=0.5"] > w["mu=0.9"] > w["full"]
    assert w["none"] > 1.05 * w["full"]
    assert w["stiff"] == pytest.approx(w["full"], rel=1e-6)
    # full bond is the monolithic mesh: identical matrices and displacements
    mono = quarter_model(1)
    assert mono.n_free == models["full"].n_free
    assert (mono.stiffness() != models["full"].stiffness()).nnz == 0
    assert np.array_equal(mono.static_deflection(WHEEL).u, sols["full"].u)
    # no bond lets the layers slip; better bonding slips less
    slip = {k: np.abs(models[k].interface_slip(sols[k].u)[:, 3:]).max() for k in ("none", "mu=0.1", "mu=0.9")}
    assert slip["none"] > slip["mu=0.1"] > slip["mu=0.9"] > 0
    assert slip["none"] > 1e-3 * w["none"]
    assert models["full"].interface_slip(sols["full"].u).shape[0] == 0


# -- factorisation, Newmark effective matrix, Drucker–Prager, Lysmer, VTU ------------------------------


def test_sequential_and_parallel_factors_agree():
    m = Pavement.wang2020().build("hex8", "coarse")
    b = np.random.default_rng(1).standard_normal(m.n_free)
    seq = m.factor(parallel=False)
    par = m.factor(parallel=True)
    assert seq.residual < 1e-10 and par.residual < 1e-10
    assert np.allclose(seq.solve(b), par.solve(b), rtol=1e-9, atol=0)


def test_drucker_prager_geostatic_and_warning():
    """Gravity on a laterally confined column: sigma_v = -rho g d, sigma_h = nu/(1-nu) sigma_v."""
    pav, spec = column([SOIL], [12])
    m = pav.build("hex8", spec)
    res = m.drucker_prager(cohesion=20e3, friction_angle=25.0)
    d = -res["centres"][:, 2]
    sv = -SOIL.rho * GRAVITY * d
    sh = SOIL.nu / (1 - SOIL.nu) * sv
    i1 = sv + 2 * sh
    j2 = (sv - sh) ** 2 / 3
    phi = math.radians(25.0)
    alpha = 2 * math.sin(phi) / (math.sqrt(3) * (3 - math.sin(phi)))
    k = 6 * 20e3 * math.cos(phi) / (math.sqrt(3) * (3 - math.sin(phi)))
    assert np.allclose(res["utilisation"], np.sqrt(j2) / (k - alpha * i1), rtol=1e-6)
    assert res["max"] < 1
    with pytest.warns(UserWarning, match="Drucker-Prager"):
        m.drucker_prager(cohesion=100.0, friction_angle=1.0)


def test_lysmer_boundary_dashpots_and_no_static_solution():
    pav, spec = column([SOIL], [6])
    m = pav.build("hex8", spec, boundary="lysmer")
    bottom = np.flatnonzero(m.nodes[:, 2] == -SOIL.thickness)
    v = np.zeros(m.n_free)
    v[m.dof_map[bottom, 2]] = 1.0
    assert np.all(m.dof_map[bottom, 2] >= 0)  # the bottom is free
    vp, vs = SOIL.wave_speeds
    # the Rayleigh part of a uniform translation is a0 * mass; the dashpot part is rho Vp A
    f1, f2 = m.rayleigh_frequencies
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    a0 = 2 * SOIL.zeta * w1 * w2 / (w1 + w2)
    ones = np.zeros(m.n_free)
    ones[m.dof_map[:, 2]] = 1.0
    power = ones @ (m.damping() @ ones) - a0 * (ones @ (m.mass() @ ones))
    # bottom: normal dashpot rho Vp over 1 m^2; four sides: tangential rho Vs over 4 x 6 m^2
    assert power == pytest.approx(SOIL.rho * (vp * 1.0 + vs * 4 * SOIL.thickness), rel=1e-10)
    with pytest.raises(ValueError, match="lysmer"):
        m.static_deflection(WheelLoad(0.5, 0.5, 1e3))


def test_vtu_export_roundtrip(tmp_path):
    meshio = pytest.importorskip("meshio")
    for element in ("hex8", "hex20"):
        m = Pavement.wang2020().build(element, "coarse")
        sol = m.static_deflection(WheelLoad(50.0, m.pavement.wheel_tracks[0], 25e3))
        path = m.write_vtu(tmp_path / f"road_{element}.vtu", sol.u)
        back = meshio.read(path)
        assert back.points.shape == m.nodes.shape
        assert back.cells[0].data.shape == m.elements.shape
        assert np.allclose(back.point_data["displacement"], m.nodal_displacements(sol.u))


@pytest.mark.parametrize("element", ["hex8", "hex20"])
def test_surface_interpolation_reproduces_nodal_field_and_load_work(element):
    """Weights interpolate a field that the element reproduces exactly (linear in x, y) and a point
    load does the same work as the interpolated displacement (consistency: f·u = F w(x, y))."""
    m = Pavement.wang2020().build(element, "coarse")
    u = np.zeros(m.n_free)
    nz = m.dof_map[:, 2]
    ok = nz >= 0
    u[nz[ok]] = (1e-3 * m.nodes[ok, 0] - 2e-3 * m.nodes[ok, 1] + 0.5) * 1e-3
    x, y = 37.3, 9.1
    dofs, w = m.surface_interpolation(x, y)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    val = w[dofs >= 0] @ u[dofs[dofs >= 0]]
    assert val == pytest.approx((1e-3 * x - 2e-3 * y + 0.5) * 1e-3, rel=1e-12)
    f = m.point_load(x, y, -1e4)
    assert f @ u == pytest.approx(-1e4 * val, rel=1e-12)
    assert m.evaluate(u, [[x, y, 0.0]])["u"][0, 2] == pytest.approx(val, rel=1e-12)


def test_bonding_hex20_interfaces():
    """The hex20 interface (8-node faces, mid-edge partners): k_s → ∞ tends to full bond, none slips."""
    w = {}
    for label, b in (
        ("none", "none"),
        ("mu=0.5", friction_to_shear_stiffness(0.5)),
        ("stiff", 1e18),
        ("full", "full"),
    ):
        m = quarter_model(1, "hex20", bonding=(b,) * 4)
        s = m.static_deflection(WHEEL)
        w[label] = -s.deflection(0, 0)[0]
        if label == "none":
            assert np.abs(m.interface_slip(s.u)[:, 3:]).max() > 1e-3 * w[label]
    assert w["none"] > w["mu=0.5"] > w["full"]
    assert w["stiff"] == pytest.approx(w["full"], rel=1e-6)


def test_progress_messages_on_stderr(capsys):
    m = Pavement.wang2020().build("hex8", "coarse", progress=True)
    m.static_deflection(WheelLoad(50.0, 8.375, 25e3))
    err = capsys.readouterr().err
    for stage in ("meshing + pattern", "assembling stiffness", "factorising K", "solving"):
        assert f"[hbr.pavement] {stage}" in err
    assert err.count(" s") >= 4


@pytest.fixture(scope="module")
def coarse():
    return Pavement.wang2020().build("hex8", "coarse")


def test_surface_interpolation_takes_arrays(coarse):
    m = coarse
    u = np.zeros(m.n_free)
    nz = m.dof_map[:, 2]
    ok = nz >= 0
    u[nz[ok]] = (1e-3 * m.nodes[ok, 0] - 2e-3 * m.nodes[ok, 1] + 0.5) * 1e-3  # linear: reproduced exactly
    x, y = np.array([[10.0, 37.3], [55.5, 80.0]]), 9.1
    dofs, w = m.surface_interpolation(x, y)
    assert dofs.shape[:2] == (2, 2) and w.shape == dofs.shape
    val = np.where(dofs >= 0, w * u[np.maximum(dofs, 0)], 0.0).sum(axis=-1)
    assert val == pytest.approx((1e-3 * x - 2e-3 * y + 0.5) * 1e-3, rel=1e-12)
    d1, w1 = m.surface_interpolation(37.3, 9.1)
    assert np.array_equal(d1, dofs[0, 1]) and np.array_equal(w1, w[0, 1])


def test_post_processing_refuses_nan_and_bad_shapes_by_name(coarse):
    m = coarse
    u = np.zeros(m.n_free)
    with pytest.raises(
        ValueError, match=r"^points must have shape \(n, 3\) \(x, y, z in m\), got shape \(4, 2\)"
    ):
        m.evaluate(u, np.zeros((4, 2)))  # was a Rust PanicException
    with pytest.raises(ValueError, match=r"^points contains 1 non-finite"):
        m.evaluate(u, [[1.0, 2.0, np.nan]])
    with pytest.raises(ValueError, match=r"^u contains 1 non-finite"):
        m.evaluate(np.r_[np.nan, u[1:]], [[1.0, 2.0, 0.0]])
    with pytest.raises(ValueError, match=rf"^u must have shape \({m.n_free}\)"):
        m.evaluate(u[:-1], [[1.0, 2.0, 0.0]])
    with pytest.raises(ValueError, match=r"^f contains 1 non-finite"):
        m.solve(np.r_[np.inf, u[1:]])
    with pytest.raises(ValueError, match=r"^fz must be a finite number in N, got nan"):
        m.point_load(10.0, 5.0, float("nan"))
    with pytest.raises(ValueError, match=r"^x contains 1 non-finite"):
        m.surface_interpolation(float("nan"), 5.0)
    with pytest.raises(ValueError, match=r"^y must lie on the road"):
        m.surface_interpolation(10.0, -1.0)
    with pytest.raises(ValueError, match=r"^force must be a finite number in N, got nan"):
        WheelLoad(1.0, 1.0, float("nan"))
    with pytest.raises(ValueError, match=r"^width must be a positive finite number in m"):
        WheelLoad(1.0, 1.0, 1e4, width=0.0)


def test_core_bindings_check_shapes_instead_of_panicking(coarse):
    core = coarse._core
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\)"):
        core.evaluate(np.zeros(coarse.n_free), np.zeros((2, 2)), [-1, -1])
    with pytest.raises(ValueError, match="layers must give one entry per point"):
        core.evaluate(np.zeros(coarse.n_free), np.zeros((2, 3)), [-1])
    with pytest.raises(ValueError, match=r"points must have shape \(n, 2\)"):
        core.surface_weights(np.zeros((2, 1)))
    with pytest.raises(ValueError, match=r"rects must have shape \(n, 5\)"):
        core.pressure_load(np.zeros((1, 3)), np.zeros((0, 4)))


def test_numpy_layer_values_are_valid():
    la = Layer(thickness=np.float64(0.1), E=np.int64(5), nu=np.float32(0.25), rho=2400)
    assert la.E == 5
    for bad in ({"E": "5e9"}, {"E": True}, {"nu": None}, {"rho": 1 + 0j}):
        ((name, value),) = bad.items()
        with pytest.raises(ValueError, match=rf"^{name} must be .*, got {re.escape(repr(value))}"):
            Layer(**({"thickness": 0.1, "E": 1e9, "nu": 0.25, "rho": 2400.0} | bad))


@pytest.mark.parametrize("lane", [1, 6])
def test_edge_lanes_mesh_on_the_coarse_preset(lane):
    # Both tracks of an edge lane once shared their nearest grid line ("use a smaller dy", which a
    # scenario cannot set); each track is now a grid line of its own.
    pav = Pavement.wang2020(lane=lane)
    m = pav.build("hex8", "coarse")
    ys = np.unique(m.nodes[:, 1])
    for t in pav.wheel_tracks:
        assert np.min(np.abs(ys - t)) < 1e-12
    assert np.all(np.diff(ys) >= 0.2 * 2.5)
