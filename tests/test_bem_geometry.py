"""Shapes and BEM boundaries: dilated polygon, element numbering, disk nodes, centroid."""

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pybsem.bem import Disk, Spheropolygon, boundary_of
from pybsem.shapes import Shape, disk, make_shape


def _random_shape(seed, a=1.5e-3):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(10, 2)) * 0.01
    return Spheropolygon(pts[ConvexHull(pts).vertices], a)


@pytest.mark.parametrize("seed", [0, 1])
def test_dilated_polygon(seed):
    sp = _random_shape(seed)
    a = sp.sphero_radius
    vs = sp.dilated_vertices()
    n = sp.n_vertices
    for v in range(n):
        for e in ((v - 1) % n, v):     # V*_v on the offset lines of edges v-1 and v
            d = (vs[v] - sp.vertices[e]) @ sp.edge_normals[e]
            assert d == pytest.approx(a, rel=1e-12)
    b = sp.boundary()
    # elements tile the dilated edges in order, eq. 29 numbering
    for e in range(n):
        k = np.arange(b.edge_offsets[e], b.edge_offsets[e + 1])
        assert np.all(b.element_edge[k] == e)
        assert np.array_equal(b.element_rank[k], np.arange(k.size))
        assert np.allclose(b.starts[k[0]], vs[e]) and np.allclose(b.ends[k[-1]], vs[(e + 1) % n])
        L = np.linalg.norm(vs[(e + 1) % n] - vs[e])
        assert k.size == max(1, round(L / a))
        assert np.allclose(b.lengths[k], L / k.size)
    assert np.allclose(b.ends, np.roll(b.starts, -1, axis=0))
    # outward normals, counter-clockwise
    assert np.all(b.signed_distance(b.midpoints + 1e-6 * b.normals) > 0)
    assert np.all(b.signed_distance(b.midpoints - 1e-6 * b.normals) < 0)


def test_centroid_and_area_against_a_fine_polygon():
    sp = _random_shape(3, a=2e-3)
    th = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    cloud = (sp.vertices[:, None, :]
             + sp.sphero_radius * np.stack([np.cos(th), np.sin(th)], 1)[None]).reshape(-1, 2)
    P = cloud[ConvexHull(cloud).vertices]
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    A = c.sum() / 2
    cen = np.array([((x + xn) * c).sum(), ((y + yn) * c).sum()]) / (6 * A)
    assert sp.area == pytest.approx(A, rel=1e-6)
    assert np.allclose(sp.centroid, cen, atol=1e-8)


def test_disk_nodes():
    d = Disk(0.1, 224)
    assert np.allclose(d.node_angles, 2 * np.pi * np.arange(224) / 224)
    ends = [math.radians(x) for x in (82.5, 97.5, 262.5, 277.5)]
    d = Disk(0.1, 224, nodes_at=ends)
    b = d.boundary()
    assert b.n_elements == 224
    for a in ends:
        assert np.min(np.abs(np.angle(np.exp(1j * (d.node_angles - a))))) < 1e-14
    assert np.allclose(np.hypot(*b.nodes.T), 0.1)
    # element sizes stay close to uniform
    assert b.lengths.max() / b.lengths.min() < 1.05
    assert np.all(b.element_edge == -1)
    assert Disk(0.1, 50).boundary(element_length=2 * np.pi * 0.1 / 80).n_elements == 80
    with pytest.raises(ValueError):
        Disk(0.1, 2)


def test_boundary_of():
    d = boundary_of(disk(0.02), disk_elements=64)
    assert isinstance(d, Disk) and d.radius == 0.02 and d.n_elements == 64
    tri = make_shape("tri", [[0, 0], [0.01, 0], [0, 0.01]], 1e-3)
    sp = boundary_of(tri)
    assert isinstance(sp, Spheropolygon) and np.array_equal(sp.vertices, tri.vertices)
    assert sp.sphero_radius == tri.sphero_radius
    # one area and centroid for both: the shape template's
    assert sp.area == tri.area and np.array_equal(sp.centroid, tri.centroid)
    with pytest.raises(ValueError, match="origin"):
        boundary_of(Shape("off", [[0.001, 0.0]], 0.02))
    with pytest.raises(ValueError, match="rounded segments"):
        boundary_of(make_shape("seg", [[-0.01, 0.0], [0.01, 0.0]], 1e-3))
    with pytest.raises(TypeError):
        boundary_of(sp)
