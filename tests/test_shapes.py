"""Tests of pybsem.shapes: geometry against independent oracles, the shape file, the CLI."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pybsem import shapes as S

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ---------------------------------------------------------------- oracles (independent)


def hull_oracle(vertices, a, m=20000):
    """Area, centroid, polar moment about the centroid of the spheropolygon, from the
    convex hull of every vertex dilated by a fine m-gon (the Minkowski sum of a convex
    polygon and a disk is the hull of the vertex disks), integrated by Green's theorem."""
    t = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    circ = a / np.cos(np.pi / m) * np.column_stack([np.cos(t), np.sin(t)])
    # circumscribed and inscribed m-gons bracket the disk; average their results
    res = []
    for scale in (1.0, np.cos(np.pi / m)):
        pts = (np.asarray(vertices)[:, None, :] + scale * circ[None, :, :]).reshape(-1, 2)
        hull = ConvexHull(pts)
        p = pts[hull.vertices]  # counter-clockwise for 2D
        x0, y0 = p[:, 0], p[:, 1]
        x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
        c = x0 * y1 - x1 * y0
        area = c.sum() / 2
        cx = ((x0 + x1) * c).sum() / (6 * area)
        cy = ((y0 + y1) * c).sum() / (6 * area)
        jxx = ((x0**2 + x0 * x1 + x1**2) * c).sum() / 12
        jyy = ((y0**2 + y0 * y1 + y1**2) * c).sum() / 12
        polar_c = jxx + jyy - area * (cx * cx + cy * cy)
        res.append(np.array([area, cx, cy, polar_c]))
    return 0.5 * (res[0] + res[1])


def grid_oracle(vertices, a, n=1500):
    """Midpoint-rule quadrature of the point-in-spheropolygon indicator on an n x n grid."""
    v = np.asarray(vertices, float)
    r = np.max(np.hypot(v[:, 0], v[:, 1])) + a
    h = 2 * r / n
    g = -r + h * (np.arange(n) + 0.5)
    X, Y = np.meshgrid(g, g)
    P = np.column_stack([X.ravel(), Y.ravel()])
    nv = len(v)
    if nv == 1:
        d = np.hypot(P[:, 0] - v[0, 0], P[:, 1] - v[0, 1])
    else:
        d = np.full(len(P), np.inf)
        for e in range(nv):
            A, B = v[e], v[(e + 1) % nv]
            AB = B - A
            t = np.clip(((P - A) @ AB) / (AB @ AB), 0, 1)
            Q = A + t[:, None] * AB
            d = np.minimum(d, np.hypot(*(P - Q).T))
        if nv >= 3:  # inside the core: distance 0
            inside = np.ones(len(P), bool)
            for e in range(nv):
                A, B = v[e], v[(e + 1) % nv]
                inside &= (B[0] - A[0]) * (P[:, 1] - A[1]) - (B[1] - A[1]) * (P[:, 0] - A[0]) >= 0
            d[inside] = 0.0
    w = (d <= a).astype(float) * h * h
    area = w.sum()
    c = (w[:, None] * P).sum(0) / area
    polar_c = (w * ((P - c) ** 2).sum(1)).sum()
    return np.array([area, c[0], c[1], polar_c])


def some_shapes():
    yield S.disk(0.02)
    yield from S.paper_shapes()[1:]
    yield S.regular_polygon(3, 1e-3, 2e-3, "tri")
    yield S.regular_polygon(4, 2.0, 0.3, "sq", rotation=0.3)
    yield S.ellipse_polygon(2.5, 1e-3, 12, 1e-3)
    # an irregular convex polygon, deliberately off-centre
    yield S.Shape("irr", [[0.1, 0.0], [0.5, 0.05], [0.62, 0.4], [0.3, 0.7], [0.0, 0.35]], 0.04)
    yield S.Shape("seg", [[-0.3, 0.1], [0.5, 0.4]], 0.1)


@pytest.mark.parametrize("shape", list(some_shapes()), ids=lambda s: s.name)
def test_area_centroid_inertia_against_hull_quadrature(shape):
    area, cx, cy, polar_c = hull_oracle(shape.vertices, shape.sphero_radius)
    scale = shape.bounding_radius
    assert shape.area == pytest.approx(area, rel=1e-8)
    assert np.allclose(shape.centroid, [cx, cy], rtol=0, atol=1e-8 * scale)
    assert shape.inertia == pytest.approx(polar_c / area, rel=1e-8)


@pytest.mark.parametrize("shape", [S.paper_shapes()[3], S.Shape(
    "irr", [[0.1, 0.0], [0.5, 0.05], [0.62, 0.4], [0.3, 0.7], [0.0, 0.35]], 0.04),
    S.Shape("seg", [[-0.3, 0.1], [0.5, 0.4]], 0.1)], ids=lambda s: s.name)
def test_area_centroid_inertia_against_grid_indicator(shape):
    area, cx, cy, polar_c = grid_oracle(shape.vertices, shape.sphero_radius)
    scale = shape.bounding_radius
    assert shape.area == pytest.approx(area, rel=2e-4)
    assert np.allclose(shape.centroid, [cx, cy], rtol=0, atol=2e-4 * scale)
    assert shape.inertia == pytest.approx(polar_c / area, rel=5e-4)


def test_closed_forms():
    a = 0.1
    sq = S.Shape("sq", [[-1, -1], [1, -1], [1, 1], [-1, 1]], a)
    assert sq.area == pytest.approx(4 + 8 * a + math.pi * a * a, rel=1e-14)
    seg = S.Shape("seg", [[-1, 0], [1, 0]], a)
    assert seg.area == pytest.approx(2 * 2 * a + math.pi * a * a, rel=1e-14)
    d = S.disk(0.02)
    assert d.is_disk and d.area == pytest.approx(math.pi * 4e-4, rel=1e-15)
    assert d.inertia == pytest.approx(0.5 * 0.02**2, rel=1e-15)
    assert d.circularity == pytest.approx(1.0, rel=1e-14)
    assert d.bounding_radius == 0.02
    # perimeter B0 + 2 pi a
    assert sq.perimeter == pytest.approx(8 + 2 * math.pi * a, rel=1e-14)
    assert sq.circularity == pytest.approx(4 * math.pi * sq.area / sq.perimeter**2)


def test_centring():
    irr = S.make_shape("irr", [[0.1, 0.0], [0.5, 0.05], [0.62, 0.4], [0.3, 0.7], [0.0, 0.35]],
                       0.04)
    assert np.allclose(irr.centroid, 0, atol=1e-15)
    assert irr.bounding_radius == pytest.approx(
        np.max(np.hypot(*irr.vertices.T)) + 0.04, rel=1e-15)


def test_paper_set():
    sh = S.paper_shapes()
    assert [s.name for s in sh] == ["disk", "dodecagon", "decagon", "octagon"]
    for s in sh:
        assert s.area == pytest.approx(4 * math.pi * 1e-4, rel=1e-13)
        assert np.allclose(s.centroid, 0, atol=1e-17)
    assert sh[0].sphero_radius == 0.02
    assert [s.sphero_radius for s in sh[1:]] == [1e-3] * 3
    assert [s.n_vertices for s in sh] == [1, 12, 10, 8]
    cr = [s.circularity for s in sh]
    assert cr == sorted(cr, reverse=True) and cr[0] == pytest.approx(1.0)


def test_generators_area_exact():
    for n in (3, 5, 8, 12, 40):
        s = S.regular_polygon(n, 0.5, 0.05)
        assert s.area == pytest.approx(0.5, rel=1e-13)
    for ar in (1.0, 1.5, 3.0):
        s = S.ellipse_polygon(ar, 1e-3, 20, 1e-3)
        assert s.area == pytest.approx(1e-3, rel=1e-13)
        xs, ys = s.vertices.T
        assert (xs.max() - xs.min()) / (ys.max() - ys.min()) == pytest.approx(ar, rel=1e-12)
    with pytest.raises(S.ShapeError):
        S.regular_polygon(6, 1e-7, 1e-3)  # smaller than pi a^2


def test_validity():
    with pytest.raises(S.ShapeError, match="clockwise"):
        S.Shape("cw", [[0, 0], [0, 1], [1, 0]], 0.1)
    with pytest.raises(S.ShapeError, match="convex"):
        S.Shape("nc", [[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], 0.1)
    with pytest.raises(S.ShapeError, match="convex"):  # collinear vertex
        S.Shape("col", [[0, 0], [1, 0], [2, 0], [1, 1]], 0.1)
    with pytest.raises(S.ShapeError, match="degenerate"):
        S.Shape("deg", [[0, 0], [1, 0], [2, 0]], 0.1)
    with pytest.raises(S.ShapeError, match="sphero_radius"):
        S.Shape("r0", [[0, 0]], 0.0)
    with pytest.raises(S.ShapeError):
        S.Shape("empty", np.zeros((0, 2)), 0.1)
    with pytest.raises(S.ShapeError, match="name"):
        S.Shape("bad name", [[0, 0]], 0.1)
    s = S.disk(1.0)
    with pytest.raises(Exception):
        s.vertices[0, 0] = 1.0  # read-only


# ---------------------------------------------------------------- the file


def test_roundtrip(tmp_path):
    sh = list(some_shapes())
    sh = [s.centred() for s in sh]
    p = tmp_path / "s.txt"
    S.write_shape_file(p, sh)
    back = S.read_shape_file(p)
    assert [s.name for s in back] == [s.name for s in sh]
    for a, b in zip(sh, back):
        assert b.sphero_radius == a.sphero_radius
        assert np.allclose(a.vertices, b.vertices, rtol=0, atol=1e-16 * a.bounding_radius)
        assert np.allclose(b.centroid, 0, atol=1e-15 * a.bounding_radius)


def test_read_example_and_centring(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text(
        "# comment\n\nversion 1  # trailing comment\n"
        "shape disk\nsphero_radius 0.02\nvertices 1\n0.5 0.5\n\n"
        "shape sq\nsphero_radius 0.1\nvertices 4\n1 1\n3 1\n3 3\n1 3\n"
    )
    d, sq = S.read_shape_file(p)
    assert d.is_disk and np.array_equal(d.vertices, [[0.0, 0.0]])
    assert np.allclose(sq.vertices, [[-1, -1], [1, -1], [1, 1], [-1, 1]], atol=1e-15)


BAD = [
    ("shape a\n", 1, "version 1"),
    ("version 2\n", 1, "version"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 1\n0 0\nshape a\nsphero_radius 0.1\n"
     "vertices 1\n0 0\n", 6, "duplicate"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 3\n0 0\n1 0\n", 6, "vertex lines"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 3\n0 0\n1 0\nshape b\n", 7, "vertex lines"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 1\n0 0\n1 0\n", 6, "more vertex lines"),
    ("version 1\nshape a\nsphero_radius 0.1x\nvertices 1\n0 0\n", 3, "0.1x"),
    ("version 1\nshape a\nsphero_radius -1\nvertices 1\n0 0\n", 3, "-1"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 1\n0 zz\n", 5, "zz"),
    ("version 1\nshape a\nradius 0.1\n", 3, "unknown keyword 'radius'"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 3\n0 0\n0 1\n1 0\n", 2, "clockwise"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 4\n0 0\n2 0\n1 0.1\n1 2\n", 2, "convex"),
    ("version 1\nshape a b\n", 2, "shape NAME"),
    ("version 1\nshape a.b\n", 2, "a.b"),
    ("version 1\nshape a\nsphero_radius 0.1\nvertices 0\n", 4, "vertex count"),
    ("version 1\nshape a\nvertices 1\n0 0\n", 3, "before 'sphero_radius'"),
    ("version 1\n", 1, "no shapes"),
]


@pytest.mark.parametrize("text,line,needle", BAD)
def test_errors_name_file_line_value(tmp_path, text, line, needle):
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(S.ShapeFileError) as ei:
        S.read_shape_file(p)
    msg = str(ei.value)
    assert msg.startswith(f"{p}:{line}:"), msg
    assert needle in msg, msg
    assert ei.value.line == line
    assert isinstance(ei.value, ValueError)


def test_missing_file(tmp_path):
    with pytest.raises(S.ShapeFileError, match="cannot read"):
        S.read_shape_file(tmp_path / "nope.txt")


# ---------------------------------------------------------------- CLI


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "pybsem.shapes", *args], env=env,
                          capture_output=True, text=True)


def test_cli_paper_matches_committed_inputs(tmp_path):
    out = tmp_path / "shapes.txt"
    r = run_cli("paper", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "octagon" in r.stdout
    committed = os.path.join(ROOT, "inputs", "shapes.txt")
    assert out.read_text() == open(committed).read()
    sh = S.read_shape_file(out)
    assert [s.name for s in sh] == ["disk", "dodecagon", "decagon", "octagon"]


def test_cli_append_and_info(tmp_path):
    out = tmp_path / "s.txt"
    assert run_cli("regular", "6", "--area", "1e-3", "--sphero-radius", "1e-3", "-o",
                   str(out), "--quiet").returncode == 0
    assert run_cli("ellipse", "2", "--area", "1e-3", "--vertices", "10", "--sphero-radius",
                   "1e-3", "-o", str(out), "--append", "--quiet").returncode == 0
    assert run_cli("disk", "--area", "1e-3", "-o", str(out), "--append",
                   "--quiet").returncode == 0
    r = run_cli("info", str(out))
    assert r.returncode == 0
    assert "hexagon" in r.stdout and "ellipse10_ar2" in r.stdout and "disk" in r.stdout
    sh = S.read_shape_file(out)
    assert [s.area for s in sh] == pytest.approx([1e-3] * 3, rel=1e-12)


def test_cli_help_and_error(tmp_path):
    r = run_cli("--help")
    assert r.returncode == 0 and "paper" in r.stdout and "ellipse" in r.stdout
    bad = tmp_path / "bad.txt"
    bad.write_text("version 1\nshape a\nsphero_radius nope\n")
    r = run_cli("info", str(bad))
    assert r.returncode == 2
    assert f"{bad}:3" in r.stderr and "nope" in r.stderr
