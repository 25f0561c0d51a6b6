"""StressSolver: invariances, load imbalance, contact-force path on polygons (section-cut
equilibrium oracle), caching, displacements, API checks."""

import math
import warnings

import numpy as np
import pytest

import pybsem
from pybsem.bem import coupling, regularise
from pybsem.frames import principal_stresses, rotate_stress


def regular(n, r=0.02, rot=0.0):
    ang = np.arange(n) * 2 * np.pi / n + rot
    return r * np.c_[np.cos(ang), np.sin(ang)]


def rot(th):
    return np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])


def pentagon_contacts(shape):
    """A balanced contact set: an active vertex contact and passive contacts."""
    v = shape.vertices
    n1, n2 = shape.edge_normals[-1], shape.edge_normals[0]
    p0 = v[0] + 6e-4 * (n1 + n2) / np.linalg.norm(n1 + n2)         # at vertex 0
    e = 2                                                             # opposite edge
    p1 = 0.5 * (v[2] + v[3]) + 5e-4 * shape.edge_normals[e]
    d = p1 - p0
    d /= np.linalg.norm(d)
    f = 3e4 * d                                                       # squeeze along p0-p1
    return np.array([f, -f]), np.array([p0, p1]), [("active", 0), ("passive", e)]


def test_rotation_covariance():
    shape = pybsem.Spheropolygon(regular(5, rot=0.3) * [1.0, 0.7], 1e-3)
    f, p, roles = pentagon_contacts(shape)
    th = 0.83
    Rm = rot(th)
    shape_r = pybsem.Spheropolygon(shape.vertices @ Rm.T, 1e-3)
    pts = np.array([[0.0, 0.0], [0.004, -0.002], [-0.006, 0.003]])
    s1 = pybsem.StressSolver(shape, load_model="paper").stress(pts, forces=f, at=p, roles=roles)
    s2 = pybsem.StressSolver(shape_r, load_model="paper").stress(pts @ Rm.T, forces=f @ Rm.T, at=p @ Rm.T,
                                             roles=roles)
    assert np.abs(rotate_stress(s1, th) - s2).max() < 1e-9 * np.abs(s1).max()


def test_shear_modulus_exact_and_poisson_to_discretisation_error():
    shape = pybsem.Spheropolygon(regular(6), 1e-3)
    f, p, roles = pentagon_contacts(shape)
    pts = np.array([[0.0, 0.0], [0.005, 0.006], [-0.01, 0.002]])
    kw = dict(forces=f, at=p, roles=roles)
    ref = pybsem.StressSolver(shape, load_model="paper").stress(pts, **kw)
    scale = np.abs(ref).max()
    g = pybsem.StressSolver(shape, shear_modulus=7e10, load_model="paper").stress(pts, **kw)
    assert np.abs(g - ref).max() < 1e-12 * scale
    # corner point loads on single elements: discretisation error ~1e-5 here
    for nu in (0.0, 0.45):
        s = pybsem.StressSolver(shape, poisson=nu, load_model="paper").stress(pts, **kw)
        assert np.abs(s - ref).max() < 1e-4 * scale
    ps = pybsem.StressSolver(shape, plane="stress", load_model="paper").stress(pts, **kw)
    assert np.abs(ps - ref).max() < 1e-4 * scale
    # the paper's constant elements depend on nu more (their error is larger)
    c0 = pybsem.StressSolver(shape, scheme="constant", poisson=0.0, load_model="paper").stress(pts, **kw)
    c1 = pybsem.StressSolver(shape, scheme="constant", poisson=0.45, load_model="paper").stress(pts, **kw)
    assert np.abs(c0 - c1).max() > 5 * np.abs(
        pybsem.StressSolver(shape, poisson=0.45, load_model="paper").stress(pts, **kw)
        - pybsem.StressSolver(shape, poisson=0.0, load_model="paper").stress(pts, **kw)).max()


def _section_resultant(solver, y0, load, n=48):
    """int sigma_yy dx and int sigma_xy dx across the BEM domain along y = y0."""
    b = solver.boundary
    xs = []   # intersections of y = y0 with the convex boundary polygon
    for A, B in zip(b.starts, b.ends):
        if (A[1] - y0) * (B[1] - y0) < 0:
            xs.append(A[0] + (y0 - A[1]) / (B[1] - A[1]) * (B[0] - A[0]))
    x0, x1 = min(xs), max(xs)
    # Gauss-Legendre in u with x = x0 + (x1 - x0) (1 - cos(pi u)) / 2: points cluster
    # at the cut's ends, next to the loaded boundary
    g, w = np.polynomial.legendre.leggauss(n)
    u = 0.5 * (g + 1)
    x = x0 + (x1 - x0) * 0.5 * (1 - np.cos(np.pi * u))
    wx = 0.5 * w * (x1 - x0) * 0.5 * np.pi * np.sin(np.pi * u)
    sig = solver.stress(np.c_[x, np.full(n, y0)], **load)
    return wx @ sig[:, 1], wx @ sig[:, 2]


def test_polygon_contact_path_section_equilibrium():
    """Pentagon, vertex 0 on top: an active vertex contact there, a passive contact on
    the bottom edge (collinear, balanced), and a horizontal passive pair on the side
    edges. The stress resultant over a horizontal cut equals the force on the part
    above it (equilibrium of that part: an oracle independent of the BEM)."""
    shape = pybsem.Spheropolygon(regular(5, rot=np.pi / 2), 1e-3)
    v = shape.vertices
    top = v[0] + np.array([0.0, 6e-4])
    F = np.array([6e3, -2.5e4])                       # ON the particle at its top vertex
    yb = v[2, 1] - 5e-4                               # bottom edge 2 is horizontal
    bot = top + (yb - top[1]) / F[1] * F              # on the line of action of F
    yc = 0.3 * v[1, 1] + 0.7 * v[2, 1]
    left = np.array([v[1, 0] + (yc - v[1, 1]) / (v[2, 1] - v[1, 1]) * (v[2, 0] - v[1, 0]), yc])
    left = left + 5e-4 * shape.edge_normals[1]
    right = np.array([-left[0], left[1]])
    Q = 1e4
    load = dict(forces=np.array([F, -F, [Q, 0.0], [-Q, 0.0]]),
                at=np.array([top, bot, left, right]),
                roles=[("active", 0), ("passive", 2), ("passive", 1), ("passive", 3)])
    s = pybsem.StressSolver(shape, load_model="paper")
    imb = s.imbalance(**load)
    assert np.hypot(*imb.contact_force) < 1e-9 and abs(imb.contact_moment) < 1e-9
    # the elements carry the forces at their midpoints, not at the contact points: a
    # small moment the solver removes with the balancing projection (reported)
    assert 0 < imb.relative_moment < 1e-3
    t = s.contact_tractions(**load)
    Pm = regularise.balancing_projection(s.element_midpoints, s.element_lengths)
    fb = (Pm @ t.ravel()).reshape(-1, 2) * s.element_lengths[:, None]
    P = np.abs(F).max()
    for y0 in (v[2, 1] + 2e-3, yc - 3e-3, yc + 3e-3, 0.0, 0.6 * v[0, 1]):
        Fy, Fx = _section_resultant(s, y0, load)
        above = load["at"][:, 1] > y0
        # equilibrium of the part above the cut, with the contact forces ...
        assert abs(Fy - load["forces"][above, 1].sum()) < 5e-3 * P
        assert abs(Fx - load["forces"][above, 0].sum()) < 5e-3 * P
        # ... and exactly (to discretisation error) with the balanced element forces
        up = s.element_midpoints[:, 1] > y0
        assert abs(Fy - fb[up, 1].sum()) < 2e-4 * P
        assert abs(Fx - fb[up, 0].sum()) < 2e-4 * P


def test_contact_path_equals_traction_path():
    shape = pybsem.Spheropolygon(regular(5, rot=0.2), 1e-3)
    f, p, roles = pentagon_contacts(shape)
    s = pybsem.StressSolver(shape, load_model="paper")
    pts = np.array([[0.0, 0.001], [0.003, -0.004]])
    t = s.contact_tractions(f, p, roles)
    assert np.allclose(coupling.contact_tractions(s, f, p, roles), t)
    a = s.stress(pts, forces=f, at=p, roles=roles)
    b = s.stress(pts, traction=t)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-6)


def test_unbalanced_load_is_reported_and_its_balanced_part_solved():
    shape = pybsem.Spheropolygon(regular(8), 1e-3)
    s = pybsem.StressSolver(shape, load_model="paper")
    rng = np.random.default_rng(0)
    t = np.zeros((s.n_elements, 2))
    k = rng.choice(s.n_elements, 5, replace=False)
    t[k] = rng.normal(size=(5, 2)) * 1e6
    F = (t * s.element_lengths[:, None]).sum(0)
    M = np.sum((s.element_midpoints[:, 0] * t[:, 1] - s.element_midpoints[:, 1] * t[:, 0])
               * s.element_lengths)
    pts = np.array([[0.0, 0.0], [0.01, 0.003]])
    with pytest.warns(RuntimeWarning, match="imbalance"):
        sig, info = s.stress(pts, traction=t, return_info=True)
    assert np.allclose(info.force, F) and math.isclose(info.moment, M, rel_tol=1e-12)
    assert info.relative > 0.1
    P = regularise.balancing_projection(s.element_midpoints, s.element_lengths)
    tb = (P @ t.ravel()).reshape(-1, 2)
    bal = s.imbalance(tb)
    assert bal.relative_force < 1e-12 and bal.relative_moment < 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb = s.stress(pts, traction=tb)
    assert np.allclose(sig, sb, rtol=1e-12, atol=1e-9 * np.abs(sb).max())
    # a balanced load is left alone by the projection
    assert np.allclose(P @ tb.ravel(), tb.ravel(), atol=1e-9 * np.abs(tb).max())
    # no warning when disabled
    s.warn_imbalance = None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.stress(pts, traction=t)


def test_bordered_and_lutz_agree():
    shape = pybsem.Spheropolygon(regular(7) * [1.0, 0.6], 1e-3)
    f, p, roles = pentagon_contacts(shape)
    pts = np.array([[0.0, 0.0], [0.006, 0.002]])
    for scheme in ("quadratic", "constant"):
        a = pybsem.StressSolver(shape, scheme=scheme, load_model="paper").stress(pts, forces=f, at=p, roles=roles)
        b = pybsem.StressSolver(shape, scheme=scheme, regularisation="lutz", load_model="paper").stress(
            pts, forces=f, at=p, roles=roles)
        # equal up to how each absorbs the discrete inconsistency of the right-hand side
        assert np.abs(a - b).max() < (1e-5 if scheme == "quadratic" else 1e-4) * np.abs(a).max()


def test_operator_cache_and_sparse_columns():
    s = pybsem.StressSolver(pybsem.Disk(0.02, 64), load_model="paper")
    pts = np.array([[0.0, 0.0], [0.005, 0.001]])
    K1 = s.operator(pts)
    K2 = s.operator(pts.copy())
    assert K1 is K2 and K1.shape == (6, 2 * 64)
    t = np.zeros((64, 2))
    t[3] = [1e5, 2e5]
    t[40] = [-3e5, 1e4]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sig = s.stress(pts, traction=t)
    assert np.allclose(sig.ravel(), K1 @ t.ravel())
    s.cache_size = 1
    s.operator(pts + 1e-4)
    assert len(s._ops) == 1


def test_points_outside_are_nan_and_trusted_masks():
    d = pybsem.StressSolver(pybsem.Disk(0.02, 100), load_model="paper")
    l = d.element_lengths.max()
    r = np.array([0.0, 0.02 - 0.6 * l, 0.02 - 0.4 * l, 0.03])
    pts = np.c_[r, np.zeros(4)]
    assert d.trusted(pts).tolist() == [True, True, False, False]
    sig = d.stress(pts, forces=[[-1e3, 0.0], [1e3, 0.0]], at=[[0.02, 0.0], [-0.02, 0.0]],
                   roles="disk")
    assert np.all(np.isfinite(sig[:3])) and np.all(np.isnan(sig[3]))
    shape = pybsem.Spheropolygon(regular(4, rot=np.pi / 4), 1e-3)
    s = pybsem.StressSolver(shape, load_model="paper")
    h = 0.02 / math.sqrt(2)
    pts = np.array([[0.0, 0.0], [h - 1e-5, 0.0], [h + 5e-4, 0.0], [h + 2e-3, 0.0]])
    assert s.trusted(pts).tolist() == [True, True, False, False]
    assert s.inside(pts).tolist() == [True, True, True, False]


def test_displacement_patch():
    """Interior and boundary displacements of the patch test: the exact linear field
    up to one rigid-body motion."""
    shape = pybsem.Spheropolygon(regular(5), 1e-3)
    G, nu = 2e9, 0.2
    s = pybsem.StressSolver(shape, shear_modulus=G, poisson=nu, load_model="paper")
    s0 = np.array([[2e6, 5e5], [5e5, -1e6]])
    t = s.element_normals @ s0.T
    eps = (s0 - nu * np.trace(s0) * np.eye(2)) / (2 * G)     # plane strain
    ub = s.boundary_displacement(traction=t)
    x = s.displacement_nodes
    # rigid motion = ub - eps x, must be c + w k x x
    r = ub - x @ eps.T
    A = np.zeros((2 * len(x), 3))
    A[0::2, 0] = 1
    A[1::2, 1] = 1
    A[0::2, 2] = -x[:, 1]
    A[1::2, 2] = x[:, 0]
    c, *_ = np.linalg.lstsq(A, r.ravel(), rcond=None)
    assert np.abs(A @ c - r.ravel()).max() < 1e-10 * np.abs(ub).max()
    pts = np.array([[0.0, 0.0], [0.01, -0.005]])
    ui = s.displacement(pts, traction=t)
    Ai = np.zeros((4, 3))
    Ai[0::2, 0] = 1
    Ai[1::2, 1] = 1
    Ai[0::2, 2] = -pts[:, 1]
    Ai[1::2, 2] = pts[:, 0]
    assert np.allclose(ui.ravel(), (pts @ eps.T).ravel() + Ai @ c, atol=1e-10 * np.abs(ub).max())


def test_principal_stresses():
    th = 0.4
    s1, s2 = 3e6, -1e6
    R = rot(th)
    S = R @ np.diag([s1, s2]) @ R.T
    out = principal_stresses([[S[0, 0], S[1, 1], S[0, 1]]])[0]
    assert np.allclose(out[:2], [s1, s2]) and math.isclose(out[2], th)
    assert pybsem.principal_stresses is principal_stresses


def test_element_layout_and_paper_rule():
    shape = pybsem.Spheropolygon(regular(8, r=0.0195), 1e-3)
    s = pybsem.StressSolver(shape, load_model="paper")
    b = s.boundary
    assert s.element_midpoints.shape == (s.n_elements, 2)
    assert s.element_normals.shape == (s.n_elements, 2)
    assert s.element_lengths.shape == (s.n_elements,)
    # dilated edges parallel to the core edges at distance a, elements ~ a long
    for e in range(8):
        ks = np.nonzero(s.element_edges == e)[0]
        assert np.all(np.diff(ks) == 1) and ks[0] == b.edge_offsets[e]   # eq. 29 numbering
        d = (s.element_midpoints[ks] - shape.vertices[e]) @ shape.edge_normals[e]
        assert np.allclose(d, 1e-3)
        assert np.allclose(s.element_normals[ks], shape.edge_normals[e])
        L = np.linalg.norm(b.edge_ends[e] - b.edge_starts[e])
        assert len(ks) == round(L / 1e-3)
    assert np.all(np.abs(s.element_lengths / 1e-3 - 1) < 0.1)
    assert pybsem.StressSolver(pybsem.Disk(0.02), load_model="paper").n_elements == 300
    assert pybsem.StressSolver(shape, element_length=2e-3, load_model="paper").n_elements < s.n_elements // 1.8


def test_errors():
    with pytest.raises(ValueError, match="two-vertex"):
        pybsem.Spheropolygon([[0, 0], [0.01, 0]], 1e-3)
    with pytest.raises(ValueError, match="Disk"):
        pybsem.Spheropolygon([[0, 0]], 1e-3)
    with pytest.raises(ValueError, match="clockwise"):
        pybsem.Spheropolygon(regular(5)[::-1], 1e-3)
    with pytest.raises(ValueError, match="convex"):
        pybsem.Spheropolygon([[0, 0], [0.02, 0], [0.005, 0.005], [0, 0.02]], 1e-3)
    s = pybsem.StressSolver(pybsem.Disk(0.02, 32), load_model="paper")
    with pytest.raises(ValueError, match="exactly one"):
        s.stress([[0, 0]])
    with pytest.raises(ValueError, match="shape"):
        s.stress([[0, 0]], traction=np.zeros((31, 2)))
    with pytest.raises(ValueError, match="scheme"):
        pybsem.StressSolver(pybsem.Disk(0.02, 32), scheme="cubic", load_model="paper")
    with pytest.raises(ValueError, match="plane"):
        pybsem.StressSolver(pybsem.Disk(0.02, 32), plane="membrane", load_model="paper")
    with pytest.raises(ValueError, match="poisson"):
        pybsem.StressSolver(pybsem.Disk(0.02, 32), poisson=0.5, load_model="paper")


def test_lazy_top_level_import():
    import subprocess
    import sys
    code = ("import sys, pybsem; assert pybsem.__version__ == '0.1.0'; "
            "assert 'numba' not in sys.modules and 'pybsem.bem.solver' not in sys.modules; "
            "pybsem.Disk; assert 'numba' not in sys.modules; pybsem.StressSolver")
    subprocess.run([sys.executable, "-c", code], check=True)
