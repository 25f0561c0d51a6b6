"""pybsem.dem: the numba kernels and the numpy twin agree to 1e-12 on random scenes."""

import math

import numpy as np
import pytest

from pybsem.dem import Scene, closest_feature_nb, closest_features, uniaxial_scene
from pybsem.shapes import disk, make_shape, regular_polygon

REL = 1e-12


def random_shapes():
    # bounding radii all close to 0.02 m, so that a lattice of them is nearly dense
    return [
        disk(0.02, "disk"),
        disk(0.018, "small_disk"),
        regular_polygon(3, 6.2e-4, 2e-3, "triangle"),
        regular_polygon(4, 8.3e-4, 1e-3, "square"),
        regular_polygon(8, 4e-4 * math.pi, 1e-3, "octagon"),
        make_shape("pentagon", [[0, 0], [0.03, -0.005], [0.035, 0.01], [0.02, 0.025], [-0.004, 0.012]], 1.5e-3),
        make_shape("segment", [[-0.015, 0.0], [0.015, 0.004]], 3e-3),
    ]


def random_scene(seed, rules, backend, steps=5000):
    """A mixed packing (disks, polygons, a segment) from random orientations and
    velocities, compressed by the bar for a few thousand steps: every kind of contact, with
    history. The state is copied into a fresh scene of the requested backend."""
    shapes = random_shapes()
    rng = np.random.default_rng(seed)
    kw = dict(rules=rules, damp_normal=0.15, damp_local=0.2, mu=0.4, dt=1e-5)
    src = uniaxial_scene([shapes[k] for k in rng.permutation(len(shapes))] * 3, n_per_layer=4,
                         layers=5, seed=seed, gap=-0.06, bar_force=-2e5, **kw)
    src.velocity = rng.normal(0, 0.5, (src.n, 2))
    src.step(steps)
    sc = Scene(src.shapes, src._shp, src.positions, src.theta, velocity=src.velocity,
               omega=src.omega, ids=src.ids[::-1].copy(), walls=src.walls,
               bar=src.bar, damp_normal=0.15, damp_local=0.2, mu=0.4, dt=1e-5, rules=rules,
               backend=backend)
    # ids reversed (not in index order); the history re-keyed accordingly
    new_id = dict(zip(src.ids.tolist(), sc.ids.tolist()))
    hist = {}
    for (a, b, code), xi in src.history.items():
        a2, b2 = new_id[a], (b if b < 0 else new_id[b])
        hist[(a2, b2, code)] = xi
    sc.history = hist
    return sc


def close(a, b, scale):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.all(np.abs(a - b) <= REL * np.maximum(scale, np.abs(a)))


def compare(s1, s2):
    r1, r2 = s1.result(), s2.result()
    assert np.array_equal(r1.raw_int, r2.raw_int)
    fscale = np.abs(r1.raw_float[:, 6:10]).max()
    assert close(r1.raw_float[:, :5], r2.raw_float[:, :5], 1.0)  # p, N, delta
    assert close(r1.raw_float[:, 5], r2.raw_float[:, 5], np.abs(r1.raw_float[:, 5]).max())
    assert close(r1.raw_float[:, 6:], r2.raw_float[:, 6:], fscale)
    assert close(r1.force, r2.force, fscale)
    assert close(r1.torque, r2.torque, fscale * 0.05)
    assert close(r1.bar_reaction, r2.bar_reaction, fscale)
    h1, h2 = s1.history, s2.history
    assert h1.keys() == h2.keys()
    assert close(list(h1.values()), list(h2.values()), max(map(abs, h1.values())))
    for name in ("positions", "velocity", "theta", "omega"):
        assert close(getattr(s1, name), getattr(s2, name), np.abs(getattr(s1, name)).max())
    assert close([s1.bar_y, s1.bar_velocity], [s2.bar_y, s2.bar_velocity], 1.0)
    c1, c2 = r1.contacts, r2.contacts
    assert np.array_equal(c1[["id", "partner", "vertex", "edge", "role", "first"]],
                          c2[["id", "partner", "vertex", "edge", "role", "first"]])


@pytest.mark.filterwarnings("ignore:.*overlap beyond the sphero-radius")
@pytest.mark.parametrize("rules", ["continuous", "v1"])
@pytest.mark.parametrize("seed", [0, 1])
def test_numba_equals_numpy_on_random_scenes(rules, seed):
    a = random_scene(seed, rules, "numba")
    b = random_scene(seed, rules, "numpy")
    a.compute_forces()
    b.compute_forces()
    compare(a, b)
    # these scenes exercise every branch: vertex and edge features, disks, walls, the bar
    ci = a.result().raw_int
    assert set(ci[:, 3].tolist()) == {0, 1, 2}
    assert (ci[:, 1] == -5).any()
    for _ in range(3):
        a.step(10)
        b.step(10)
        compare(a, b)
    assert a.step_count == b.step_count == 30
    assert a.result().raw_int.shape[0] >= 10


def test_closest_point_of_an_outside_vertex_is_on_a_facing_edge():
    """The closest-feature rule takes the minimum over the edges that face X (cross < 0);
    for points outside the core it is the minimum over every edge (computed here with its
    own arithmetic), as the convexity of the core says."""
    rng = np.random.default_rng(11)
    for shape in random_shapes():
        V = shape.vertices @ np.array([[0.6, -0.8], [0.8, 0.6]]).T + [0.3, -0.1]
        n = V.shape[0]
        if n < 3:
            continue
        X = np.vstack([rng.uniform(-0.05, 0.05, (400, 2)) + [0.3, -0.1],
                       V + 0.004 * rng.normal(size=V.shape)])
        A, B = V, np.roll(V, -1, axis=0)
        ab = B - A
        w = X[:, None, :] - A[None]
        t = np.clip((w * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0.0, 1.0)
        Y = A[None] + t[..., None] * ab[None]
        d2_all = ((Y - X[:, None, :]) ** 2).sum(-1).min(1)
        ref = closest_features(X, V)
        out = ~ref["inside"]
        assert out.sum() > 100
        np.testing.assert_allclose(ref["d2"][out], d2_all[out], rtol=1e-14, atol=1e-30)
        gv = np.ascontiguousarray(V)
        for k in np.flatnonzero(out):
            d2 = closest_feature_nb(X[k, 0], X[k, 1], gv, 0, n)[2]
            assert abs(d2 - d2_all[k]) <= 1e-14 * d2_all[k]


def test_closest_feature_twins_on_random_points():
    rng = np.random.default_rng(7)
    for shape in random_shapes():
        V = shape.vertices @ np.array([[0.6, -0.8], [0.8, 0.6]]).T + [0.3, -0.1]
        n = V.shape[0]
        X = rng.uniform(-0.05, 0.05, (400, 2)) + [0.3, -0.1]
        # also points exactly on the vertex normals' boundaries (feature ties)
        X = np.vstack([X, V + 0.004 * rng.normal(size=V.shape), V])
        ref = closest_features(X, V)
        gv = np.ascontiguousarray(V)
        for k, x in enumerate(X):
            yx, yy, d2, kind, idx, inside, cr = closest_feature_nb(x[0], x[1], gv, 0, n)
            assert (kind, idx, inside) == (ref["kind"][k], ref["index"][k], ref["inside"][k])
            assert d2 == ref["d2"][k] and yx == ref["y"][k, 0] and yy == ref["y"][k, 1]
        # an oracle independent of both: the distance to the core by dense sampling
        if n >= 2:
            t = np.linspace(0, 1, 2001)
            E = np.roll(V, -1, axis=0)[: (n if n >= 3 else 1)]
            S = V[: E.shape[0]]
            pts = (S[:, None, :] + t[None, :, None] * (E - S)[:, None, :]).reshape(-1, 2)
            dmin = np.sqrt(((X[:, None, :] - pts[None]) ** 2).sum(-1)).min(1)
            out = ~ref["inside"]
            assert np.all(np.sqrt(ref["d2"][out]) <= dmin[out] + 1e-12)
            assert np.all(dmin[out] - np.sqrt(ref["d2"][out]) < 2e-5)
