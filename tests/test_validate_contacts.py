"""The contact-load FEM reference (P4, scikit-fem) against closed forms, and the BEM against it.

Small fast cases; the full study is ``python -m pybsem.validate contacts``.
"""

import math

import numpy as np
import pytest

from pybsem.validate import contact_cases as cc
from pybsem.validate.fem_contacts import Outline, Patch, flamant, hertz_half_width, patch_effect

P = 2.5e4


def _needs_fem():
    pytest.importorskip("skfem", reason="the FEM reference needs scikit-fem (the fem extra)")
    pytest.importorskip("triangle", reason="the FEM reference meshes with triangle (fem extra)")


# -- geometry and loads (no FEM) ----------------------------------------------------------
def test_outline_of_the_octagon():
    v, a = cc._octagon(), cc.SPHERO_RADIUS
    rounded = Outline.spheropolygon(v, a)
    sharp = Outline.spheropolygon(v, a, rounded=False)
    core = np.hypot(*(np.roll(v, -1, 0) - v).T).sum()
    assert rounded.length == pytest.approx(core + 2 * math.pi * a, rel=1e-12)
    # the dilated polygon's perimeter: core + 2 a n tan(pi/n)
    assert sharp.length == pytest.approx(core + 2 * a * 8 * math.tan(math.pi / 8), rel=1e-12)
    s = np.linspace(0, rounded.length, 97)[:-1]
    X, N, T = rounded.frame(s)
    assert np.abs(rounded.depth(X)).max() < 1e-15
    assert np.abs(rounded.depth(X + 0.8e-3 * N) - 0.8e-3).max() < 1e-12  # < a: also on arcs
    ds = np.abs(np.mod(rounded.project(X) - s + 0.5 * rounded.length, rounded.length)
                - 0.5 * rounded.length)
    assert ds.max() < 1e-12
    # the contact point of the Brazilian octagon: an edge midpoint at apothem + a
    top = cc.make_case("brazilian_octagon").contacts[0].point
    assert top[1] == pytest.approx(cc.OCTAGON_CIRCUMRADIUS * math.cos(math.pi / 8) + a)


@pytest.mark.parametrize("name", cc.CASES)
def test_cases_balance(name):
    c = cc.make_case(name)
    F, X = c.forces, c.points
    assert np.abs(F.sum(0)).max() < 1e-10 * P
    assert abs((X[:, 0] * F[:, 1] - X[:, 1] * F[:, 0]).sum()) < 1e-10 * P * 0.02
    assert np.abs(c.outline.depth(X)).max() < 1e-15


def test_hertz_and_mindlin_profiles():
    o = Outline.spheropolygon(cc._octagon(), cc.SPHERO_RADIUS)
    s0 = o.project(cc.make_case("brazilian_octagon").points[:1])[0]
    _, n0, t0 = o.frame(s0)
    b = hertz_half_width(P, 1e-3, 2e9, 0.2)
    # contact-loads.md: E = 4.8 GPa, E* = 2.5 GPa, b ~ 0.11 mm, p0 ~ 140 MPa
    assert b == pytest.approx(math.sqrt(4 * P * 1e-3 / (math.pi * 2.5e9)), rel=1e-12)
    assert b == pytest.approx(0.113e-3, rel=0.01)
    assert 2 * P / (math.pi * b) == pytest.approx(141e6, rel=0.01)
    for ratio in (0.2, 0.6, 1.0):
        Q = ratio * 0.5 * P
        pt = Patch(s0, P * n0[0] + Q * t0[0], b, mu=0.5)
        c = pt.stick_half_width(o)
        assert c == pytest.approx(b * math.sqrt(1 - ratio), abs=1e-15)
        u = np.linspace(-b, b, 200001)
        p, q = pt.profiles(u, o)
        du = u[1] - u[0]
        assert np.trapezoid(p, dx=du) == pytest.approx(P, rel=1e-6)
        assert np.trapezoid(q, dx=du) == pytest.approx(Q, rel=1e-5)
        assert np.all(q <= 0.5 * p + 1e-6 * P / b)                    # Coulomb everywhere
        stick = np.abs(u) > c
        assert np.allclose(q[stick], 0.5 * p[stick])                 # slip zones: q = mu p


def test_flamant_traction_free_on_its_line():
    """The kernel the patch effect is built from: zero traction on the boundary line."""
    x = np.column_stack([np.linspace(-0.01, 0.01, 11), np.zeros(11)])
    x = x[np.abs(x[:, 0]) > 0]
    s = flamant(x, [0.0, 0.0], [3e3, 2e4])
    assert np.abs(s[:, 1]).max() < 1e-9 and np.abs(s[:, 2]).max() < 1e-9   # y: the normal
    # below a normal force: sigma_yy = -2 F / (pi r)
    assert flamant([[0.0, 0.004]], [0, 0], [0, 2e4])[0, 1] == pytest.approx(
        -2 * 2e4 / (math.pi * 0.004))


# -- the FEM reference ---------------------------------------------------------------------
def _disk_fem(h, grading, b=2e-4):
    from pybsem.validate.fem_contacts import ContactFEM

    R = cc.DISK_RADIUS
    o = Outline.disk(R)
    patches = [Patch(0.0, np.array([0.0, P]), b), Patch(math.pi * R, np.array([0.0, -P]), b)]
    return o, patches, ContactFEM(o, patches, h=h, grading=grading)


def test_fem_disk_against_the_closed_form_and_its_convergence():
    """Two diametral point-like loads on the disk: Flamant's closed form (oracles.py).

    The FEM's patches (b = 0.2 mm) differ from point forces by O((b/r)^2): the half-plane
    estimate of that difference (patch_effect) brings the FEM to the point-force solution.
    """
    _needs_fem()
    from pybsem.validate import oracles

    X = np.array([[0.0, 0.0], [0.005, 0.003], [0.01, -0.008], [0.012, 0.0],
                  [0.0, 0.015], [0.0, -0.013]])          # the last two: 5 and 7 mm from a load
    ex = oracles.diametral_point_loads(X, P, cc.DISK_RADIUS)
    S = np.abs(ex[:4]).max()
    o, patches, coarse = _disk_fem(6e-3, 0.5)
    *_, fine = _disk_fem(4e-3, 0.35)
    eff = patch_effect(X, o, patches)
    e_coarse = np.abs(coarse.run(X) - eff - ex).max(1) / S
    s_fine = fine.run(X)
    e_fine = np.abs(s_fine - eff - ex).max(1) / S
    assert e_fine[:4].max() < 1e-4                       # measured 5.9e-5
    assert e_fine[4:].max() < 5e-4                       # measured 3.6e-4
    assert e_coarse[:4].max() > 3 * e_fine[:4].max()     # measured 7x (4.2e-4 -> 5.9e-5)
    # the patch effect is real at 5 mm (2.0e-3 of S) and the estimate removes it
    raw = np.abs(s_fine - ex).max(1) / S
    assert raw[4] > 1e-3 and e_fine[4] < raw[4] / 5
    assert fine.imbalance["relative_force"] < 1e-12
    assert fine.imbalance["relative_moment"] < 1e-12
    assert fine.reaction < 1e-9 * P


def test_fem_hertz_line_contact_on_a_flat_edge():
    """Hertz on the Brazilian octagon's top edge: p0 and tau_1 = 0.3003 p0 at 0.7862 b.

    The finite body adds its own smooth stress (~3e-3 p0 at the contact) to the half-plane
    solution: tau_max comes out 0.5 % above it, at the same depth (measured on 2 meshes).
    """
    _needs_fem()
    from pybsem.validate import contacts

    rows = contacts.hertz_axis(levels=((4e-3, 0.3),), models=(), log=lambda *a: None)
    r = rows[0]
    assert abs(r["p0_err"]) < 1e-3                       # measured 1.9e-5
    assert 0 < r["tau_err"] < 1e-2                       # measured +5.4e-3
    assert abs(r["z_err"]) < 2e-3                        # measured 1.8e-4
    assert r["profile_err"] < 5e-3                       # measured 3.3e-3


def test_bem_paper_rule_against_the_fem_with_the_same_element_loads():
    """Give the FEM exactly the paper's element loads (uniform tractions on the dilated
    polygon): the BEM then differs from it only by its discretisation, far below the
    paper rule's error against point forces (the error is the load model). The Brazilian
    octagon: its element loads keep the contacts' moment (zero), so the BEM's balancing
    correction does nothing and the FEM's supports carry nothing."""
    _needs_fem()
    import warnings

    import pybsem
    from pybsem.validate import contacts
    from pybsem.validate.fem_contacts import ContactFEM

    case = cc.make_case("brazilian_octagon")
    pts, band, _ = cc.sample_points(case, spacing=4e-3, n_stations=16)
    deep = band == "deep"
    solver = pybsem.StressSolver(case.shape, element_length=2e-3, load_model="paper")
    outline, patches = contacts.paper_load_patches(case, solver)
    fem = ContactFEM(outline, patches, h=4e-3, grading=0.4)
    ref = fem.run(pts[deep])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bem = solver.stress(pts[deep], forces=case.forces, at=case.points, roles=case.roles)
    S = contacts.normaliser(ref, band[deep])
    err = np.abs(bem - ref).max(axis=1).max() / S
    assert fem.imbalance["relative_force"] < 1e-12      # the rule keeps the resultant
    assert fem.imbalance["relative_moment"] < 1e-12
    assert err < 5e-4                                   # measured 9.6e-5


def test_bem_point_forces_against_the_fem_deep_inside():
    """Three passive contacts with friction, off the edge midpoints: the point-force model
    meets the deep target (0.3 % of S) at the default 1 mm elements, where the paper's rule
    is off by 5.7 %. FEM: P4, h = 3 mm, grading 0.5 (its own deep error ~2e-4 of S)."""
    _needs_fem()
    import pybsem
    from pybsem.validate import contacts
    from pybsem.validate.fem_contacts import ContactFEM

    case = cc.make_case("three_passive")
    pts, band, _ = cc.sample_points(case, spacing=4e-3, n_stations=24)
    pts = pts[band == "deep"]
    fem = ContactFEM(case.outline, contacts.fem_patches(case, "point"), h=3e-3, grading=0.5)
    ref = fem.run(pts)
    S = contacts.normaliser(ref, np.full(len(pts), "deep"))
    err = {}
    for model in ("point", "paper"):
        solver = pybsem.StressSolver(case.shape, element_length=1e-3, load_model=model)
        bem = solver.stress(pts, forces=case.forces, at=case.points, roles=case.roles)
        err[model] = np.abs(bem - ref).max(axis=1).max() / S
    assert err["point"] < 1e-3                           # measured 2.1e-4 (FEM-limited)
    assert err["paper"] > 2e-2                           # measured 5.7e-2


def test_contacts_command_refuses_unknown_names(capsys):
    from pybsem.validate.__main__ import main

    assert main(["contacts", "--models", "point,lumped", "--report-only"]) == 2
    err = capsys.readouterr().err
    assert "'lumped'" in err and "point, hertz, paper" in err
    assert main(["contacts", "--cases", "octagon", "--report-only"]) == 2
    assert "'octagon'" in capsys.readouterr().err


# -- the report's verdicts (no FEM) ---------------------------------------------------------
def _bem_row(case, model, h, band, err):
    return {"case": case, "model": model, "scheme": "quadratic", "element_length": h,
            "band": band, "err_max": err}


def _fem_rows(case, floor):
    # a two-level ladder: the coarse level's distance to the finest is the FEM's accuracy
    return [{"case": case, "loads": "point", "band": "deep", "ndof": n, "diff_max": d}
            for n, d in ((1e4, floor), (4e4, 0.0))]


def test_report_targets_verdicts():
    """The page's pass/fail: deep and 2-5 mm at 1 mm, and the cut of the deep error from 1 to
    0.5 mm: against the FEM where the 0.5 mm error is above 3x the FEM's accuracy, else
    against the finer BEM (the self-convergence rows), else not measurable."""
    from pybsem.validate.contacts_report import targets

    bem, fem, own = [], [], []
    for case, deep, mid, self_ in (
            ("good", (8e-4, 2e-4, 5e-5, 1.5e-5), 5e-3, None),       # 4x: met
            ("slow", (4e-4, 2e-4, 9e-5, 4e-5), 5e-3, None),         # 2.2x: not met
            ("floor", (1.6e-4, 4e-5, 1.5e-5, 1.4e-5), 5e-3,         # at the FEM's 1e-5:
             (1.6e-4, 4e-5, 1e-5, 2.5e-6)),                         # 4x against itself
            ("nothing", (8e-5, 2e-5, 1.5e-5, 1.4e-5), 5e-3, None),  # not measurable
            ("shallow", (8e-4, 2e-4, 5e-5, 1e-5), 2e-2, None)):     # 2-5 mm 2 %: not met
        for h, d in zip((2e-3, 1e-3, 5e-4, 2.5e-4), deep):
            bem.append(_bem_row(case, "point", h, "deep", d))
        bem.append(_bem_row(case, "point", 1e-3, "2-5mm", mid))
        fem += _fem_rows(case, 1e-5)
        for h, d in zip((2e-3, 1e-3, 5e-4, 2.5e-4), self_ or ()):
            own.append(_bem_row(case, "point", h, "deep", d))
    got = {r[0]: r for r in targets(bem, fem, "point", own)}
    assert got["good"][3] == pytest.approx(4.0) and got["good"][4] == pytest.approx(4.0)
    assert got["good"][-1] == "met"
    assert got["slow"][-1] == "not met"
    f = got["floor"]
    assert math.isnan(f[4]) and f[5] == 1e-5 and f[7] == pytest.approx(4.0)
    assert f[3] == pytest.approx(4.0)          # 2 -> 1 mm: 4e-5 is above 3x the floor
    assert f[-1].startswith("met (cut 1 -> 0.5 mm against the finer BEM")
    assert got["nothing"][-1].startswith("deep and 2-5 mm met; the cut is not measurable")
    assert got["shallow"][-1] == "not met"
