"""Stress against closed-form oracles (method.md section 6): Brazilian disk (Hondros),
diametral point loads (Flamant) through the contact-force path, patch test on random
convex polygons, near-boundary accuracy."""

import math

import numpy as np
import pytest

import pybsem

R, ALPHA, P = 0.1, math.radians(7.5), 1e6
ARC_ENDS = [math.pi / 2 - ALPHA, math.pi / 2 + ALPHA, 3 * math.pi / 2 - ALPHA,
            3 * math.pi / 2 + ALPHA]


def hondros(r, p=P, a=ALPHA, radius=R):
    """sigma_xx, sigma_yy along the loaded diameter (the y axis here)."""
    x = np.asarray(r, float) / radius
    A = (1 - x ** 2) * math.sin(2 * a) / (1 - 2 * x ** 2 * math.cos(2 * a) + x ** 4)
    B = np.arctan((1 + x ** 2) / (1 - x ** 2) * math.tan(a))
    return 2 * p / math.pi * (A - B), -2 * p / math.pi * (A + B)


def brazilian(n, scheme, **kw):
    """Solver and traction: pressure P on the arcs |phi -+ pi/2| < alpha, nodes at the
    arc ends."""
    if scheme is not None:
        kw["scheme"] = scheme
    s = pybsem.StressSolver(pybsem.Disk(R, n, nodes_at=ARC_ENDS), **kw)
    phi = np.arctan2(s.element_midpoints[:, 1], s.element_midpoints[:, 0])
    loaded = np.abs(np.abs(phi) - math.pi / 2) < ALPHA
    t = np.zeros((s.n_elements, 2))
    t[loaded] = -P * s.element_normals[loaded]
    return s, t


def centre_error(s, t):
    sig = s.stress([[0.0, 0.0]], traction=t)[0]
    ex, ey = hondros(0.0)
    return abs(sig[0] / ex - 1), abs(sig[1] / ey - 1), abs(sig[2]) / P


@pytest.mark.parametrize("scheme,bound", [("quadratic", 2e-5), ("linear", 1e-3)])
def test_brazilian_centre_224(scheme, bound):
    exx, eyy, exy = centre_error(*brazilian(224, scheme))
    assert max(exx, eyy) < bound and exy < 1e-12


def test_brazilian_centre_paper_scheme_is_first_order():
    """The paper's constant elements: 0.70 % at 224 elements, halving with h."""
    e224 = centre_error(*brazilian(224, "constant"))[0]
    e112 = centre_error(*brazilian(112, "constant"))[0]
    assert 5e-3 < e224 < 9e-3
    assert 1.8 < e112 / e224 < 2.4


def test_brazilian_default_scheme():
    s, t = brazilian(224, None)
    assert s.scheme == "quadratic"
    assert max(centre_error(s, t)[:2]) < 5e-3   # required: below 0.5 % at 224 elements


def test_hondros_along_the_loaded_diameter():
    s, t = brazilian(224, "quadratic")
    l = s.element_lengths.max()
    y = np.concatenate([np.linspace(-0.9, 0.9, 13) * R,
                        # approaching the loaded arc: 1, 0.25, 0.05 elements from it
                        R * math.cos(math.pi / 224) - np.array([1.0, 0.25, 0.05]) * l])
    sig = s.stress(np.c_[np.zeros_like(y), y], traction=t)
    ex, ey = hondros(y)
    assert np.abs(sig[:, 0] - ex).max() / P < 2e-4
    assert np.abs(sig[:, 1] - ey).max() / P < 2e-4
    assert np.abs(sig[:, 2]).max() / P < 1e-10


def flamant(x, y, F, radius):
    r1 = x ** 2 + (radius - y) ** 2
    r2 = x ** 2 + (radius + y) ** 2
    c = 2 * F / math.pi
    sxx = -c * (x ** 2 * (radius - y) / r1 ** 2 + x ** 2 * (radius + y) / r2 ** 2 - 0.5 / radius)
    syy = -c * ((radius - y) ** 3 / r1 ** 2 + (radius + y) ** 3 / r2 ** 2 - 0.5 / radius)
    sxy = c * (x * (radius - y) ** 2 / r1 ** 2 - x * (radius + y) ** 2 / r2 ** 2)
    return np.c_[sxx, syy, sxy]


def test_flamant_diametral_point_loads_through_the_contact_path():
    """Point loads at node angles split over the two adjacent elements: the BEM solves
    for a load smeared over 2 elements, whose distance from Flamant decays like
    (l / d)^2 (d the distance to the load point) and with 1 / N^2."""
    F, radius = 2e5, 0.02
    rng = np.random.default_rng(4)
    pts = rng.uniform(-0.6, 0.6, (40, 2)) * radius
    pts = pts[np.hypot(*pts.T) < 0.6 * radius]
    d = np.minimum(np.hypot(pts[:, 0], pts[:, 1] - radius), np.hypot(pts[:, 0], pts[:, 1] + radius))
    ex = flamant(pts[:, 0], pts[:, 1], F, radius)
    scale = 2 * F / (math.pi * radius)
    err = {}
    for n in (300, 600):
        s = pybsem.StressSolver(pybsem.Disk(radius, n), load_model="paper")
        sig, info = s.stress(pts, forces=[[0.0, -F], [0.0, F]],
                             at=[[0.0, radius], [0.0, -radius]], roles="disk",
                             return_info=True)
        assert info.relative < 1e-12 and np.allclose(info.contact_force, 0.0)
        e = np.abs(sig - ex).max(axis=1) / scale
        l = s.element_lengths.max()
        assert np.all(e <= 1.5 * (l / d) ** 2)
        err[n] = e
    assert err[300].max() < 3e-3
    worst = np.argmax(err[300])
    assert 3.5 < err[300][worst] / err[600][worst] < 4.5


def _random_convex_polygon(rng, n):
    from scipy.spatial import ConvexHull
    while True:
        pts = rng.normal(size=(3 * n, 2)) * [0.02, 0.012]
        hull = ConvexHull(pts)
        v = pts[hull.vertices]
        if len(v) >= 3:
            return v[:n] if len(v) > n and ConvexHull(v[:n]).volume > 0 else v


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_patch_test_random_convex_polygons(seed):
    rng = np.random.default_rng(seed)
    v = _random_convex_polygon(rng, 3 + seed * 2)
    a = rng.uniform(0.5e-3, 2e-3)
    shape = pybsem.Spheropolygon(v - v.mean(0), a)
    s0 = rng.normal(size=(2, 2)) * 1e6
    s0 = s0 + s0.T
    s = pybsem.StressSolver(shape, load_model="paper")
    t = s.element_normals @ s0.T
    b = s.boundary
    # interior points: random in the core, and at 1, 0.1, 1e-3 element lengths from the
    # BEM boundary at random places
    w = rng.dirichlet(np.ones(len(v)), 20)
    inner = w @ (v - v.mean(0))
    k = rng.integers(0, b.n_elements, 9)
    d = np.repeat([1.0, 0.1, 1e-3], 3) * b.lengths[k]
    foot = b.starts[k] + rng.uniform(0.05, 0.95, 9)[:, None] * (b.ends[k] - b.starts[k])
    near = foot - d[:, None] * b.normals[k]
    pts = np.vstack([inner, near])
    sig, info = s.stress(pts, traction=t, return_info=True)
    err = np.abs(sig - [s0[0, 0], s0[1, 1], s0[0, 1]]).max() / np.abs(s0).max()
    assert err < 1e-9
    assert info.relative < 1e-12


def test_patch_test_constant_scheme_only_to_discretisation_error():
    v = 0.02 * np.c_[np.cos(np.arange(5) * 2 * np.pi / 5), np.sin(np.arange(5) * 2 * np.pi / 5)]
    s = pybsem.StressSolver(pybsem.Spheropolygon(v, 1e-3), scheme="constant", load_model="paper")
    s0 = np.array([[2e6, 5e5], [5e5, -1e6]])
    sig = s.stress([[0.0, 0.0], [0.003, -0.004]], traction=s.element_normals @ s0.T)
    err = np.abs(sig - [2e6, -1e6, 5e5]).max() / 2e6
    assert 1e-12 < err < 2e-2
