"""Contact load models: half-plane particular solutions and the remainder loads.

Oracles: the closed forms of ``contact-loads.md`` (Flamant, Hertz p0 and b, McEwen's
axis profile, tau_1 = 0.30 p0 at 0.78 b, the Mindlin stick zone), the Flamant kernel
integrated over a strip by Gauss-Chebyshev quadrature (independent of the McEwen closed
forms), and fine Gauss-Legendre quadrature of the Flamant traction (independent of the
closed-form element integrals).
"""

import math

import numpy as np
import pytest

import pybsem
from pybsem.bem import halfplane as hp
from pybsem.bem import loads, patches

R_CORE, A = 0.0195, 1e-3


def octagon():
    ang = np.arange(8) * np.pi / 4 + np.pi / 8
    return pybsem.Spheropolygon(R_CORE * np.c_[np.cos(ang), np.sin(ang)], A)


def frame(theta):
    t = np.array([math.cos(theta), math.sin(theta)])
    return t, np.array([-t[1], t[0]])          # tangent, inward normal


# -- Flamant -------------------------------------------------------------------------------
def test_flamant_normal_force_on_axis_and_radial():
    P = 2.5e4
    t, v = frame(0.4)
    O = np.array([0.01, -0.02])
    z = np.array([1e-4, 1e-3, 1e-2])
    pts = O + z[:, None] * v
    s = hp.flamant_stress(pts, O, P * v)
    szz = s[:, 0] * v[0] ** 2 + s[:, 1] * v[1] ** 2 + 2 * s[:, 2] * v[0] * v[1]
    np.testing.assert_allclose(szz, -2 * P / (math.pi * z), rtol=1e-13)
    # purely radial at any point: sigma . (x rotated by 90 degrees) = 0
    rng = np.random.default_rng(0)
    q = O + rng.uniform(0.1, 1, (20, 1)) * v + rng.uniform(-1, 1, (20, 1)) * t
    F = np.array([3e3, -7e3])
    s = hp.flamant_stress(q, O, F)
    x = q - O
    xp = np.c_[-x[:, 1], x[:, 0]]
    tr = np.c_[s[:, 0] * xp[:, 0] + s[:, 2] * xp[:, 1], s[:, 2] * xp[:, 0] + s[:, 1] * xp[:, 1]]
    assert np.abs(tr).max() < 1e-12 * np.abs(s).max()
    # tension behind a tangential force
    behind = O - 1e-3 * t + 1e-4 * v
    sb = hp.flamant_stress(behind[None], O, 1e4 * t)
    assert hp.flamant_stress(behind[None], O, 1e4 * t)[0] @ [t[0] ** 2, t[1] ** 2, 2 * t[0] * t[1]] > 0
    assert sb.shape == (1, 3)
    # zero traction on the loaded line away from O
    line = O + np.array([-2e-3, -1e-4, 3e-4, 5e-3])[:, None] * t
    assert np.abs(hp.flamant_traction(line, np.tile(-v, (4, 1)), O, F)).max() < 1e-6


def test_flamant_twins_agree():
    rng = np.random.default_rng(1)
    p = rng.uniform(-1, 1, (50, 2))
    o = rng.uniform(2, 3, (4, 2))
    f = rng.normal(size=(4, 2))
    a = hp.flamant_stress(p, o, f, backend="numba")
    b = hp.flamant_stress(p, o, f, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14 * np.abs(b).max())
    g = np.array([0, 1, 1, 0])
    a = hp.flamant_stress_groups(p, o, f, g, 2, backend="numba")
    b = hp.flamant_stress_groups(p, o, f, g, 2, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14 * np.abs(b).max())


# -- elliptic strips (Hertz, Mindlin) -------------------------------------------------------
@pytest.mark.parametrize("handed", [1, -1])
@pytest.mark.parametrize("p0,q0", [(1.0, 0.0), (0.0, 1.0), (1.0, -0.4)])
def test_strip_closed_form_equals_integrated_flamant(handed, p0, q0):
    t, v = frame(0.7)
    v = handed * v
    O = np.array([0.3, -0.2])
    w = 0.11
    rng = np.random.default_rng(2)
    loc = np.c_[rng.uniform(-0.5, 0.5, 12), rng.uniform(0.05, 0.4, 12)]
    pts = O + loc[:, :1] * t + loc[:, 1:] * v
    a = hp.strip_stress(pts, O, t, v, w, p0, q0)
    b = hp.flamant_strip_quadrature(pts, O, t, v, w, p0, q0, n=2000)
    np.testing.assert_allclose(a, b, atol=1e-12 * np.abs(b).max())


def test_hertz_axis_profile_mcewen_and_max_shear():
    b, p0 = 1.1e-4, 1.4e8
    z = np.linspace(1e-3, 3, 3001) * b
    ss, sz, tsz = hp.strip_stress_local(np.zeros_like(z), z, b, p0, 0.0)
    zb = z / b
    np.testing.assert_allclose(sz, -p0 / np.sqrt(1 + zb ** 2), rtol=1e-12)
    np.testing.assert_allclose(ss, -p0 * ((1 + 2 * zb ** 2) / np.sqrt(1 + zb ** 2) - 2 * zb),
                               rtol=1e-10, atol=1e-12 * p0)
    assert np.abs(tsz).max() == 0.0
    tau1 = 0.5 * (ss - sz)
    i = np.argmax(tau1)
    assert tau1[i] / p0 == pytest.approx(0.300, abs=0.002)
    assert z[i] / b == pytest.approx(0.786, abs=0.005)


def test_hertz_surface_pressure_and_trailing_edge_tension():
    b, p0, mu = 1e-4, 1e8, 0.5
    s = np.linspace(-0.99, 0.99, 7) * b
    ss, sz, tsz = hp.strip_stress_local(s, np.zeros_like(s), b, p0, mu * p0)
    np.testing.assert_allclose(sz, -p0 * np.sqrt(1 - (s / b) ** 2), rtol=1e-12)
    np.testing.assert_allclose(tsz, -mu * p0 * np.sqrt(1 - (s / b) ** 2), rtol=1e-12)
    # full slip: surface sigma_s = -p - 2 mu p0 s / b: tension 2 mu p0 at s = -b
    np.testing.assert_allclose(ss, -p0 * np.sqrt(1 - (s / b) ** 2) - 2 * mu * p0 * s / b,
                               rtol=1e-12, atol=1e-9 * p0)
    edge = hp.strip_stress_local(np.array([-b * (1 + 1e-12)]), np.zeros(1), b, p0, mu * p0)
    assert edge[0][0] == pytest.approx(2 * mu * p0, rel=1e-5)


def test_hertz_sizes_of_the_paper_scene_and_mindlin_strips():
    G, nu, P, a = 2e9, 0.2, 2.5e4, 1e-3
    E = 2 * G * (1 + nu)
    Es = E / (2 * (1 - nu ** 2))
    assert Es == pytest.approx(2.5e9)
    strips = loads.hertz_strips(P, 0.0, a, Es, 0.5)
    (b, p0, q0), = strips
    assert b == pytest.approx(math.sqrt(4 * P * a / (math.pi * Es)))
    assert b == pytest.approx(1.13e-4, rel=0.01) and p0 == pytest.approx(1.41e8, rel=0.01)
    assert p0 == pytest.approx(2 * P / (math.pi * b)) and q0 == 0.0
    for Q in (0.1 * P, 0.3 * P, -0.45 * P):
        st = loads.hertz_strips(P, Q, a, Es, 0.5)
        c = b * math.sqrt(1 - abs(Q) / (0.5 * P))
        assert len(st) == 2 and st[1][0] == pytest.approx(c)
        # resultants of the surface tractions: P and Q
        u = np.linspace(-1, 1, 200001) * b
        q = sum(q0 * np.sqrt(np.clip(1 - (u / w) ** 2, 0, None)) for w, _, q0 in st)
        p = sum(p0 * np.sqrt(np.clip(1 - (u / w) ** 2, 0, None)) for w, p0, _ in st)
        du = u[1] - u[0]
        assert np.sum(p) * du == pytest.approx(P, rel=1e-6)
        assert np.sum(q) * du == pytest.approx(Q, rel=1e-5)
        # the stick zone: q = mu p - mu p0 (c/b) sqrt(1 - u^2/c^2), |q| < mu p inside
        inner = np.abs(u) < 0.9 * c
        ref = np.sign(Q) * 0.5 * (p - p0 * (c / b) * np.sqrt(np.clip(1 - (u / c) ** 2, 0, None)))
        np.testing.assert_allclose(q, ref, atol=1e-6 * p0)
        assert np.all(np.abs(q[inner]) < 0.5 * p[inner])
        outer = (np.abs(u) > 1.01 * c) & (np.abs(u) < b)
        np.testing.assert_allclose(np.abs(q[outer]), 0.5 * p[outer], rtol=1e-12)
    # beyond Coulomb or mu = 0: one strip carrying exactly Q
    (w, p0, q0), = loads.hertz_strips(P, 0.7 * P, a, Es, 0.5)
    assert q0 == pytest.approx(0.7 * p0)
    assert loads.hertz_strips(-1.0, 0.0, a, Es, 0.5) == []


# -- boundary of the true spheropolygon -----------------------------------------------------
def test_rounded_boundary_follows_the_spheropolygon():
    oc = octagon()
    V, T, L = oc.vertices, oc.edge_tangents, oc.edge_lengths

    def area(P):
        x, y = P.T
        return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)

    true_area = area(V) + L.sum() * A + math.pi * A * A
    for h in (1e-3, 5e-4):
        b = loads.rounded_boundary(oc, h)
        # edge nodes (and the arcs' ends) at distance a from the core polygon; the arcs'
        # inner nodes on the radius of equal area a sqrt(dphi / sin dphi)
        rel = b.nodes[:, None, :] - V[None]
        u = np.clip((rel * T[None]).sum(-1), 0, L[None])
        d = np.hypot(*(rel - u[..., None] * T[None]).transpose(2, 0, 1)).min(1)
        on_edge = b.element_vertex < 0
        first = np.r_[True, b.element_vertex[1:] != b.element_vertex[:-1]]
        plain = on_edge | first
        np.testing.assert_allclose(d[plain], A, rtol=1e-12)
        dphi = (math.pi / 4) / np.count_nonzero(b.element_vertex == 0)
        np.testing.assert_allclose(d[~plain], A * math.sqrt(dphi / math.sin(dphi)),
                                   rtol=1e-12)
        # the enclosed area: the inscribed chords' deficit 8 k (dphi - sin dphi) a^2 / 2
        # nearly removed (only the arcs' end chords keep a part of it)
        k = np.count_nonzero(b.element_vertex == 0)
        inscribed = 8 * k * 0.5 * A * A * (dphi - math.sin(dphi))
        assert 0 < true_area - area(b.nodes) < 0.2 * inscribed
        # perimeter tends to the true one (second order)
        true = oc.edge_lengths.sum() + 2 * math.pi * A
        err = true - b.lengths.sum()
        assert abs(err) < (2 * math.pi * A) * (0.25 * h / A) ** 2 / 20
        t1, t2 = b.tangents, np.roll(b.tangents, -1, axis=0)
        assert np.all(t1[:, 0] * t2[:, 1] - t1[:, 1] * t2[:, 0] > -1e-12)       # convex
        assert set(b.element_edge[on_edge]) == set(range(8))


# -- placement and the exact element integrals ----------------------------------------------
def _quadrature_forces(b, o, f, n=400):
    x, w = np.polynomial.legendre.leggauss(n)
    F, M = np.zeros((b.n_elements, 2)), 0.0
    F1 = np.zeros((b.n_elements, 2))
    for j in range(b.n_elements):
        s = (0.5 + 0.5 * x) * b.lengths[j]
        q = b.starts[j] + s[:, None] * b.tangents[j]
        sig = hp.flamant_stress_numpy(q, o, f)
        n_ = b.normals[j]
        t = -np.c_[sig[:, 0] * n_[0] + sig[:, 2] * n_[1], sig[:, 2] * n_[0] + sig[:, 1] * n_[1]]
        ww = 0.5 * b.lengths[j] * w
        F[j] = (ww[:, None] * t).sum(0)
        F1[j] = (ww[:, None] * x[:, None] * t).sum(0)          # against 2 s/L - 1 = x
        M += (ww * (q[:, 0] * t[:, 1] - q[:, 1] * t[:, 0])).sum()
    return F, M, F1


def test_point_remainder_exact_resultant_and_moment():
    oc = octagon()
    b = loads.rounded_boundary(oc)
    ap = R_CORE * math.cos(math.pi / 8) + A
    at = np.array([[0.003, ap - 2e-5],                                # passive, flat edge
                   [R_CORE * math.cos(math.pi / 8) + A * math.cos(0.5),
                    R_CORE * math.sin(math.pi / 8) + A * math.sin(0.5)]])   # on an arc
    f = np.array([[500.0, -1e4], [-2e4, -8e3]])
    o, e, xi, moved = loads.place_contacts(b, f, at)
    assert not moved.any()
    # on the line of action: the moment about the origin is the given one
    cross = lambda x, y: x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]
    np.testing.assert_allclose(cross(o, f), cross(at, f), rtol=1e-12)
    np.testing.assert_allclose(o, b.starts[e] + (xi * b.lengths[e])[:, None] * b.tangents[e])
    for c in range(2):
        ef, em = (v[0] for v in loads.point_element_forces(b, o[c][None], f[c][None],
                                                               moments=True))
        Fq, Mq, F1q = _quadrature_forces(b, o[c], f[c])
        far = np.hypot(*(b.midpoints - o[c]).T) > 2 * b.lengths
        np.testing.assert_allclose(ef[far], Fq[far], atol=1e-9 * abs(f[c]).max())
        # the first Legendre moments (the remainder's linear part) as well
        np.testing.assert_allclose(em[far], F1q[far], atol=1e-9 * abs(f[c]).max())
        # and the moment of the mean + linear representation is the exact one
        mom = ((b.midpoints[:, 0] * ef[:, 1] - b.midpoints[:, 1] * ef[:, 0]).sum()
               + (b.lengths / 2 * (b.tangents[:, 0] * em[:, 1]
                                   - b.tangents[:, 1] * em[:, 0])).sum())
        assert mom == pytest.approx(Mq, rel=1e-9, abs=1e-12 * abs(f[c]).max())
        np.testing.assert_allclose(ef.sum(0), f[c], rtol=1e-12, atol=1e-9)
        # the remainder load's moment equals the force's moment at O (quadrature)
        assert Mq == pytest.approx(float(cross(o[c:c + 1], f[c:c + 1])[0]), rel=1e-5)
        # zero on the loaded element's line
        assert np.all(ef[e[c]] == 0.0)
    g = loads.point_element_forces(b, o, f, backend="numpy", moments=True)
    for x, y in zip(loads.point_element_forces(b, o, f, moments=True), g):
        np.testing.assert_allclose(x, y, atol=1e-12 * 2e4)


def test_placement_twins_and_tangent_fallback():
    b = loads.rounded_boundary(octagon())
    rng = np.random.default_rng(4)
    at = rng.uniform(-0.021, 0.021, (200, 2))
    f = rng.normal(size=(200, 2))
    r1 = loads.place_contacts(b, f, at, backend="numba")
    r2 = loads.place_contacts(b, f, at, backend="numpy")
    for x, y in zip(r1, r2):
        np.testing.assert_array_equal(x, y)
    ap = R_CORE * math.cos(math.pi / 8) + A
    o, e, xi, moved = loads.place_contacts(b, [[1e4, 0.0]], [[0.0, ap - 1e-5]])
    assert moved[0] and o[0] == pytest.approx([0.0, ap])


def test_strip_remainder_carries_the_contact_force():
    b = loads.rounded_boundary(octagon())
    ap = R_CORE * math.cos(math.pi / 8) + A
    Es = 2.5e9
    cases = [(np.array([0.003, ap]), np.array([500.0, -2.5e4])),
             (np.array([R_CORE * math.cos(math.pi / 8) + A * math.cos(0.3),
                        R_CORE * math.sin(math.pi / 8) + A * math.sin(0.3)]),
              np.array([-2e4, -8e3]))]
    for at, f in cases:
        o, e, xi, _ = loads.place_contacts(b, f[None], at[None])
        n, t = b.normals[e[0]], b.tangents[e[0]]
        strips = loads.hertz_strips(-f @ n, f @ t, A, Es, 0.5)
        tot = sum(loads.strip_element_forces(b, o[0], e[0], *s)[0] for s in strips)
        np.testing.assert_allclose(tot.sum(0), f, rtol=1e-9, atol=1e-7 * abs(f).max())
        assert np.all(tot[e[0]] == 0.0)


def test_strip_arrays_equal_the_per_contact_strips():
    """The vectorised strips of many contacts are hertz_strips' own numbers, in order."""
    rng = np.random.default_rng(7)
    P = np.r_[rng.uniform(1e3, 5e4, 40), -1e3, 0.0, 2e4, 2e4]
    Q = np.r_[rng.uniform(-0.8, 0.8, 40) * P[:40], 0.0, 0.0, 0.0, 0.5 * 0.5 * 2e4]
    R = rng.uniform(5e-4, 2e-3, P.size)
    for mu in (0.5, 0.0):
        c, w, p0, q0, point = patches.hertz_strip_arrays(P, Q, R, 2.5e9, mu)
        ref = [(i,) + st for i in range(P.size)
               for st in loads.hertz_strips(float(P[i]), float(Q[i]), float(R[i]), 2.5e9, mu)]
        np.testing.assert_array_equal(np.c_[c, w, p0, q0], np.array(ref))
        np.testing.assert_array_equal(point, P <= 0)
    assert np.sum(np.bincount(c) == 2) == 0 and len(ref) == 42        # mu = 0: full slip


def test_batched_strip_forces_twins_agree_and_carry_the_loads():
    """All strips of several particles in one compiled loop (far elements with a few
    Gauss-Chebyshev nodes) against the per-strip vectorised code: the element forces to
    rounding (1e-13 of the largest), the first moments to 1e-9 of the largest (both
    twins are within 2-4e-10 of an 80-bit evaluation: the moment's cancellation), and
    each particle's forces sum to its contact forces."""
    b = loads.rounded_boundary(octagon())
    ap = R_CORE * math.cos(math.pi / 8) + A
    vtx = np.array([R_CORE * math.cos(math.pi / 8) + A * math.cos(0.3),
                    R_CORE * math.sin(math.pi / 8) + A * math.sin(0.3)])
    at = np.array([[0.003, ap], [0.0, -ap], vtx, [-0.004, ap]])
    f = np.array([[500.0, -2.5e4], [-3e3, 2.5e4], [-2e4, -8e3], [9e3, -1.5e4]])
    pid = np.array([0, 0, 1, 2])
    o, e, _, _ = loads.place_contacts(b, f, at)
    n, t = b.normals[e], b.tangents[e]
    c, w, p0, q0, point = patches.hertz_strip_arrays(-(f * n).sum(1), (f * t).sum(1), A,
                                                     2.5e9, 0.5)
    assert not point.any() and c.size == 7
    args = (b, o[c], e[c], w, p0, q0, pid[c], 3)
    (F1, M1), (F2, M2) = (patches.strip_element_forces_many(*args, backend=be)
                          for be in ("numba", "numpy"))
    np.testing.assert_allclose(F1, F2, rtol=0, atol=1e-13 * np.abs(F2).max())
    np.testing.assert_allclose(M1, M2, rtol=0, atol=1e-9 * np.abs(M2).max())
    np.testing.assert_allclose(F1.sum(1), [f[0] + f[1], f[2], f[3]], rtol=1e-9,
                               atol=1e-7 * 2.5e4)


def test_table_interpolates_the_exact_remainder():
    """At the table's positions the interpolated remainder is the exact one (< 1e-5 of it
    away from the loaded element; the ends are one-sided limits)."""
    b = loads.rounded_boundary(octagon())
    tab = loads.remainder_table(b)
    rng = np.random.default_rng(5)
    for j in rng.integers(b.n_elements, size=10):
        for x in (0.0, loads.TABLE_XI[1], loads.TABLE_XI[2], 1.0):
            o = b.starts[j] + x * b.lengths[j] * b.tangents[j]
            f = rng.normal(size=2)
            ef, em = loads.point_element_forces(b, o[None], f[None], moments=True)
            exact = loads.element_tractions(b, ef, em).reshape(2, -1, 2)
            cols, vals = loads.table_columns([j], [x], f[None])
            approx = (tab[:, cols[0]] @ vals[0]).reshape(2, -1, 2)
            keep = np.abs(np.arange(b.n_elements) - j) > 1
            for part in range(2):      # the element means and the linear parts
                scale = np.abs(exact[part]).max()
                np.testing.assert_allclose(approx[part][keep], exact[part][keep],
                                           atol=1e-5 * scale)



def test_table_interpolation_below_the_bem_error():
    """The point model's stress with the tabulated remainder against the same solver with
    the exact remainder of the forces where they act (no interpolation in the position),
    three passive contacts off the edge midpoints (``contact_cases.three_passive``) at
    1 mm elements: below 5e-7 of S deep and 2e-6 of S at 2-5 mm (cubic table: 2.1e-7 and
    1.1e-6; the quadratic table of three positions had 4.2e-6 and 1.4e-5, as large as the
    BEM's own deep error, 1.7e-6 against a finer BEM)."""
    import warnings
    from pybsem.bem import arcs, halfplane
    from pybsem.validate import contact_cases as cc, contacts
    case = cc.make_case("three_passive")
    pts, band, _ = cc.sample_points(case)
    s = contacts._solver(case.shape, "point", "quadratic", 1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = s.stress(pts, forces=case.forces, at=case.points, roles=case.roles)
    cl = s._contact_set(case.forces, case.points, np.zeros(3, np.int64), 1, case.roles,
                        None, None)
    b = s.boundary
    ef, em = loads.point_element_forces(b, cl.origins, cl.forces, moments=True)
    cur = arcs.element_arcs(b).curved
    assert np.all(arcs.element_arcs(b).group[cl.elements] < 0)     # on flat edges
    af, am = arcs.arc_element_forces(b, cl.origins, cl.forces, np.full(3, -1))
    J = (b.arcs.radius[cur] * b.arcs.span[cur] / b.lengths[cur])[None, :, None]
    ef[:, cur], em[:, cur] = af[:, cur] / J, am[:, cur] / J
    T = np.ascontiguousarray(loads.element_tractions(b, ef, em).T)
    T = arcs.curvature_correction(s, T)
    f, o = cl.forces, cl.origins
    T = arcs.exact_resultants(s, T, np.vstack([f.T, o[:, 0] * f[:, 1] - o[:, 1] * f[:, 0]]))
    key = s._key(pts)
    N2 = 2 * b.n_elements
    exact = (halfplane.flamant_stress_groups(pts, o, f, np.zeros(3, np.int64), 1,
                                             "numba").reshape(-1)
             + s._operator(pts, key) @ T[:N2].sum(1)
             + s._operator_linear(pts, key) @ T[N2:].sum(1)).reshape(-1, 3)
    S = 2.64e6
    for name, tol in (("deep", 5e-7), ("2-5mm", 2e-6)):
        m = band == name
        assert np.abs(table - exact)[m].max() < tol * S, name

# -- the solver's point and hertz models ----------------------------------------------------
def _diametral(x, y, R, P):
    """Closed form of two diametral point loads P at (0, +-R) (method.md, Oracles)."""
    r1 = x ** 2 + (R - y) ** 2
    r2 = x ** 2 + (R + y) ** 2
    sxx = -(2 * P / np.pi) * (x ** 2 * (R - y) / r1 ** 2 + x ** 2 * (R + y) / r2 ** 2 - 1 / (2 * R))
    syy = -(2 * P / np.pi) * ((R - y) ** 3 / r1 ** 2 + (R + y) ** 3 / r2 ** 2 - 1 / (2 * R))
    sxy = (2 * P / np.pi) * (x * (R - y) ** 2 / r1 ** 2 - x * (R + y) ** 2 / r2 ** 2)
    return np.c_[sxx, syy, sxy]


def _disk_points(R, n=1500, seed=0):
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(0, 1, n)) * R * 0.999
    t = rng.uniform(0, 2 * np.pi, n)
    return np.c_[r * np.cos(t), r * np.sin(t)], R - r


def test_point_model_disk_diametral_closed_form_and_convergence():
    R, P = 0.02, 1e4
    pts, depth = _disk_points(R)
    ex = _diametral(pts[:, 0], pts[:, 1], R, P)
    S = P / (np.pi * R)
    deep = {}
    for n in (100, 200, 400):
        s = pybsem.StressSolver(pybsem.Disk(R, n, rotation=np.pi / 2 + np.pi / n),
                                load_model="point")
        # the loads sit mid-chord (the worst place: next to two kinks of the polygon)
        sig, info = s.stress(pts, forces=[[0, -P], [0, P]], at=[[0, R], [0, -R]],
                             roles="disk", return_info=True)
        e = np.abs(sig - ex).max(1) / S
        deep[n] = e[depth >= 5e-3].max()
        assert e[(depth >= 2e-3) & (depth < 5e-3)].max() < 40 * deep[n]
        assert info.relative < 1e-12 and abs(info.contact_moment) < 1e-12
    assert deep[400] < 1.5e-3          # second order, 1.6e-2 at n = 100 (measured)
    assert deep[100] / deep[200] >= 3 and deep[200] / deep[400] >= 3


def test_point_model_loads_at_nodes_are_near_exact():
    R, P = 0.02, 1e4
    pts, depth = _disk_points(R, seed=1)
    s = pybsem.StressSolver(pybsem.Disk(R, 200, rotation=np.pi / 2), load_model="point")
    sig = s.stress(pts, forces=[[0, -P], [0, P]], at=[[0, R], [0, -R]], roles="disk")
    e = np.abs(sig - _diametral(pts[:, 0], pts[:, 1], R, P)).max(1) / (P / (np.pi * R))
    assert e[depth >= 5e-3].max() < 1.5e-4 and e[depth >= 5e-4].max() < 2e-3


def test_point_model_imbalance_is_the_data_and_stress_many_equals_the_loop():
    oc = octagon()
    s = pybsem.StressSolver(oc, load_model="point")
    ap = R_CORE * math.cos(math.pi / 8) + A
    at = np.array([[-0.002, ap], [-0.002 + 2 * ap * 0.15, -ap]])
    f = np.array([[1500.0, -1e4], [-1500.0, 1e4]])
    pts = np.array([[0.0, 0.0], [0.005, -0.003], [0.0, ap - 1e-4], [0.019, 0.0]])
    sig, info = s.stress(pts, forces=f, at=at, roles="passive", return_info=True)
    assert abs(info.contact_moment) < 1e-12 and np.abs(info.contact_force).max() < 1e-12
    # the remainder the BEM solves is balanced up to its discretisation (second order)
    assert info.relative < 1e-4
    # an unbalanced set: its imbalance reported as the data's
    f2 = f.copy()
    f2[1, 1] *= 0.9
    _, info2 = s.stress(pts, forces=f2, at=at, roles="passive", return_info=True)
    np.testing.assert_allclose(info2.contact_force, f2.sum(0))
    np.testing.assert_allclose(info2.force, f2.sum(0), rtol=1e-9, atol=1e-9)
    many = s.stress_many(pts, forces=np.r_[f2, f], at=np.r_[at, at],
                         roles=["passive"] * 4, particle=[0, 0, 1, 1])
    np.testing.assert_allclose(many[1], sig, rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="load_model='paper'"):
        s.contact_tractions(f, at, "passive")


def test_hertz_model_on_a_flat_edge_reproduces_the_hertz_axis():
    oc = octagon()
    s = pybsem.StressSolver(oc, load_model="hertz")
    ap = R_CORE * math.cos(math.pi / 8) + A
    P = 2.5e4
    at = np.array([[0.0, ap], [0.0, -ap]])
    f = np.array([[0.0, -P], [0.0, P]])
    b, p0, _ = loads.hertz_strips(P, 0.0, A, s.E_star, 0.5)[0]
    z = np.r_[1e-9, np.linspace(0.05, 3, 300) * b]
    pts = np.c_[np.zeros_like(z), ap - z]
    sig = s.stress(pts, forces=f, at=at, roles="passive")
    sz, sx = sig[:, 1], sig[:, 0]
    assert -sz[0] == pytest.approx(p0, rel=0.02)
    tau = 0.5 * (sx - sz)
    i = np.argmax(tau)
    assert tau[i] / p0 == pytest.approx(0.300, rel=0.02)
    assert z[i] / b == pytest.approx(0.786, rel=0.05)
    # converges with the element length: the peak changes by < 2 % when halved
    s2 = pybsem.StressSolver(oc, load_model="hertz", element_length=A / 2)
    sig2 = s2.stress(pts, forces=f, at=at, roles="passive")
    assert np.abs(sig2 - sig).max() < 0.02 * p0


def test_paper_model_keeps_the_dilated_polygon():
    oc = octagon()
    paper = pybsem.StressSolver(oc, load_model="paper")
    point = pybsem.StressSolver(oc, load_model="point")
    assert paper.n_elements == oc.boundary().n_elements
    np.testing.assert_array_equal(paper.boundary.nodes, oc.boundary().nodes)
    assert point.n_elements > paper.n_elements
    with pytest.raises(ValueError, match="load_model"):
        pybsem.StressSolver(oc, load_model="lumped")


def test_strip_stress_twins_agree():
    rng = np.random.default_rng(6)
    p = rng.uniform(-1, 1, (60, 2)) + [0, 1.5]
    o = rng.uniform(-0.2, 0.2, (3, 2))
    th = rng.uniform(0, 0.3, 3)
    T = np.c_[np.cos(th), np.sin(th)]
    V = np.c_[-T[:, 1], T[:, 0]]
    args = (p, o, T, V, [0.1, 0.2, 0.05], [1.0, 2.0, 0.0], [0.3, -0.5, 0.2], [0, 1, 0], 2)
    a = hp.strip_stress_groups(*args, backend="numba")
    b = hp.strip_stress_groups(*args, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13 * np.abs(b).max())


def _hertz_on_disk(R, P, n, pts, model="hertz"):
    """Stress of a disk of n elements (the loads mid-chord) under diametral loads P."""
    s = pybsem.StressSolver(pybsem.Disk(R, n, rotation=np.pi / 2 + np.pi / n),
                            load_model=model, R_star=R / 2, warn_imbalance=None)
    sig, info = s.stress(pts, forces=[[0, -P], [0, P]], at=[[0, R], [0, -R]],
                         roles="disk", return_info=True)
    return s, sig, info


def test_hertz_model_on_a_disk_puts_the_strips_on_the_circle():
    """Oracle: the diametral closed form plus, per contact, the half-plane difference of
    the Hertz strip and the point force (both on the circle's tangent at the contact);
    it leaves out the disk's part of that difference (the circle leaves the tangent by
    ``s^2 / (2 R)`` under the patch), measured 3.4e-2 of S in the band 0.5-2 mm under a
    contact (where the stress is 0.6-15 S) and 1e-3 of S >= 5 mm deep at 126 and 504
    elements alike; and the convergence from 126 to 504 elements. Measured with the
    strips on the true circle: 3.4e-2 / 9.8e-4 of S against the oracle, 1.3e-2 / 5.0e-5
    between 126 and 504 elements; with the strips on the chords (6 um inside the circle,
    before): 0.46 / 8.6e-3 and 0.41 / 7.1e-3."""
    R, P = 0.02, 2.5e4
    S = P / (np.pi * R)
    rng = np.random.default_rng(3)
    z = rng.uniform(5e-4, 2e-3, 200)
    x = rng.uniform(-1e-3, 1e-3, 200)
    near = np.c_[x, R - z]
    r = np.sqrt(rng.uniform(0, 1, 400)) * (R - 5e-3)
    t = rng.uniform(0, 2 * np.pi, 400)
    pts = np.r_[near, np.c_[r * np.cos(t), r * np.sin(t)]]
    s, sig, info = _hertz_on_disk(R, P, 126, pts)
    _, fine, _ = _hertz_on_disk(R, P, 504, pts)
    b, p0, _ = loads.hertz_strips(P, 0.0, R / 2, s.E_star, s.mu)[0]
    assert 3e-4 < b < 4e-4
    ex = _diametral(pts[:, 0], pts[:, 1], R, P)
    for sign in (1.0, -1.0):
        o, t, inw = np.array([0.0, sign * R]), np.array([-sign, 0.0]), np.array([0.0, -sign])
        ex += hp.strip_stress(pts, o[None], t[None], inw[None], b, p0, 0.0)
        ex -= hp.flamant_stress(pts, o[None], (inw * P)[None])
    e = np.abs(sig - ex).max(1) / S
    assert e[:200].max() < 5e-2 and e[200:].max() < 2e-3
    d = np.abs(sig - fine).max(1) / S
    assert d[:200].max() < 2.5e-2 and d[200:].max() < 2e-4
    assert info.relative < 1e-9 and abs(info.contact_moment) < 1e-9
    # stress_many of two sets equals the single calls
    many = s.stress_many(pts, forces=[[0, -P], [0, P], [0, -0.5 * P], [0, 0.5 * P]],
                         at=[[0, R], [0, -R]] * 2, roles="disk", particle=[0, 0, 1, 1])
    np.testing.assert_allclose(many[0], sig, rtol=1e-12, atol=1e-9 * S)
    half = s.stress(pts, forces=[[0, -0.5 * P], [0, 0.5 * P]], at=[[0, R], [0, -R]],
                    roles="disk")
    np.testing.assert_allclose(many[1], half, rtol=1e-12, atol=1e-9 * S)
