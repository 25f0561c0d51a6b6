"""pybsem.dem: single contacts against closed forms (contact-model.md sections 2-4, 6)."""

import math
import warnings

import numpy as np
import pytest

from pybsem.dem import ContactError, Scene
from pybsem.shapes import disk, make_shape

KN = 6e8


def square(half, a, name="sq"):
    h = half
    return make_shape(name, [[-h, -h], [h, -h], [h, h], [-h, h]], a)


def rot(t):
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def rows_of(res, pid):
    c = res.contacts
    return c[c["id"] == pid]


def check_newton_and_torque(sc, res):
    """Every particle-particle contact: two rows, same point, opposite forces; every
    particle's torque = sum (p - s) x F over its rows; force = sum F."""
    c = res.contacts
    pp = c[c["partner"] > 0]
    for r in pp:
        mate = pp[(pp["id"] == r["partner"]) & (pp["partner"] == r["id"]) & (pp["px"] == r["px"])
                  & (pp["py"] == r["py"])]
        assert len(mate) >= 1
        assert np.any((mate["fx"] == -r["fx"]) & (mate["fy"] == -r["fy"]))
    for k, pid in enumerate(sc.ids):
        rr = c[c["id"] == pid]
        s = sc.positions[k]
        tq = np.sum((rr["px"] - s[0]) * rr["fy"] - (rr["py"] - s[1]) * rr["fx"])
        scale = max(1.0, np.abs(rr["fx"]).sum() + np.abs(rr["fy"]).sum())
        assert abs(tq - res.torque[k]) <= 1e-12 * scale * 0.1
        assert abs(rr["fx"].sum() - res.force[k, 0]) <= 1e-12 * scale
        assert abs(rr["fy"].sum() - res.force[k, 1]) <= 1e-12 * scale


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_disk_on_each_wall(backend):
    R, d = 0.02, 1e-4
    sh = disk(R)
    # one disk per wall, each overlapping only its own wall by d
    pos = [[0.1, R - d], [0.1, 0.5 - R + d], [R - d, 0.25], [0.2 - R + d, 0.25]]
    sc = Scene([sh], [0, 0, 0, 0], pos, 0.0, walls={"ylo": 0.0, "yhi": 0.5, "xlo": 0.0, "xhi": 0.2},
               mu=0.0, backend=backend)
    res = sc.compute_forces()
    f = KN * d
    assert np.allclose(res.force, [[0, f], [0, -f], [f, 0], [-f, 0]], rtol=1e-12, atol=0)
    assert np.all(res.torque == 0.0)
    c = res.contacts
    assert list(c["partner"]) == [-3, -4, -1, -2]
    assert list(c["role"]) == ["disk"] * 4 and list(c["vertex"]) == [0] * 4
    assert list(c["edge"]) == [-1] * 4
    # contact point: the middle of the overlap
    assert np.allclose(np.column_stack([c["px"], c["py"]]),
                       [[0.1, -d / 2], [0.1, 0.5 + d / 2], [-d / 2, 0.25], [0.2 + d / 2, 0.25]],
                       rtol=0, atol=1e-15)
    assert np.allclose(c["delta"], d, rtol=1e-9)


def test_disk_under_the_bar():
    R, d = 0.02, 3e-4
    sc = Scene([disk(R)], [0], [[0.05, 0.1]], 0.0, bar=dict(y=0.1 + R - d, mass=5.0, force=-1e5),
               mu=0.0)
    res = sc.compute_forces()
    assert res.force[0, 1] == pytest.approx(-KN * d, rel=1e-12)
    assert res.bar_reaction == pytest.approx(KN * d, rel=1e-12)
    assert res.contacts["partner"][0] == -5


@pytest.mark.parametrize("ids", [(1, 2), (7, 3)])
def test_two_disks(ids):
    R1, R2, d, phi = 0.02, 0.015, 2e-4, 0.7
    u = np.array([math.cos(phi), math.sin(phi)])
    s1 = np.array([0.01, -0.02])
    s2 = s1 + (R1 + R2 - d) * u
    sc = Scene([disk(R1), disk(R2, "d2")], [0, 1], [s1, s2], 0.0, ids=ids, mu=0.0)
    res = sc.compute_forces()
    assert len(res.raw_int) == 1  # disk-disk counted once
    assert np.allclose(res.force[0], -KN * d * u, rtol=1e-10)
    assert np.allclose(res.force[1], KN * d * u, rtol=1e-10)
    p = s1 + (R1 - d / 2) * u
    c = res.contacts
    assert np.allclose(c["px"], p[0], rtol=0, atol=1e-15) and np.allclose(c["py"], p[1], atol=1e-15)
    assert set(c["role"]) == {"disk"}
    assert abs(res.torque).max() < 1e-9
    # the contact belongs to the lower id
    first = c[c["first"]]
    assert first["id"][0] == min(ids)
    check_newton_and_torque(sc, res)


@pytest.mark.parametrize("rules", ["continuous", "v1"])
def test_square_vertex_on_square_edge(rules):
    aA, aB, d = 2e-3, 1e-3, 2e-4
    A, B = square(0.01, aA, "small"), square(0.02, aB, "big")
    thA = 0.3
    # A's lowest vertex: local (-h, -h) rotated by 0.3 rad (corner at 242.2 deg)
    lv = A.vertices @ rot(thA).T
    k = int(np.argmin(lv[:, 1]))
    X = np.array([0.005, 0.02 + aA + aB - d])  # above the interior of B's top edge (edge 2)
    sA = X - lv[k]
    sc = Scene([A, B], [0, 1], [sA, [0.0, 0.0]], [thA, 0.0], ids=[1, 2], mu=0.0, rules=rules)
    res = sc.compute_forces()
    assert len(res.raw_int) == 1
    F = np.array([0.0, KN * d])
    p = X + (aA - d / 2) * np.array([0.0, -1.0])
    assert np.allclose(res.force[0], F, rtol=1e-10, atol=1e-6)
    assert np.allclose(res.force[1], -F, rtol=1e-10, atol=1e-6)
    assert res.torque[0] == pytest.approx((p[0] - sA[0]) * F[1], rel=1e-9)
    assert res.torque[1] == pytest.approx(-(p[0] - 0.0) * F[1], rel=1e-9)
    ra, rb = rows_of(res, 1)[0], rows_of(res, 2)[0]
    assert (ra["role"], ra["vertex"], ra["edge"]) == ("active", k, -1)
    assert (rb["role"], rb["vertex"], rb["edge"]) == ("passive", -1, 2)
    assert ra["px"] == pytest.approx(p[0], abs=1e-15) and ra["py"] == pytest.approx(p[1], abs=1e-15)
    assert ra["delta"] == pytest.approx(d, rel=1e-9)
    check_newton_and_torque(sc, res)


def corner_scene(ids, rules):
    """Square A's vertex 0 (local (-h, -h)) exactly on the diagonal off B's corner 2
    (the top-right one): each vertex is the other's closest feature."""
    aA, aB, d = 1e-3, 1e-3, 3e-4
    A, B = square(0.01, aA, "a"), square(0.02, aB, "b")
    g = aA + aB - d
    w = np.array([0.02, 0.02])
    sA = w + g * np.array([1, 1]) / math.sqrt(2) + np.array([0.01, 0.01])
    sc = Scene([A, B], [0, 1], [sA, [0.0, 0.0]], 0.0, ids=ids, mu=0.0, rules=rules)
    return sc, d


@pytest.mark.parametrize("ids", [(1, 2), (2, 1)])
def test_vertex_in_corner_region_v1_counted_once_from_lower_id(ids):
    sc, d = corner_scene(ids, "v1")
    res = sc.compute_forces()
    assert len(res.raw_int) == 1
    u = np.array([1, 1]) / math.sqrt(2)
    assert np.allclose(res.force[0], KN * d * u, rtol=1e-9)
    c = res.contacts
    assert np.all(c["role"] == "active")
    # found in the direction P -> Q (the lower id's vertex first)
    first = c[c["first"]][0]
    assert first["id"] == min(ids)
    lower_is_A = ids[0] < ids[1]
    v, w = (0, 2) if lower_is_A else (2, 0)
    key = (min(ids), max(ids), v * 65536 + 32768 + w)
    sc2 = Scene(sc.shapes, [0, 1], sc.positions, 0.0, ids=ids, mu=0.5, rules="v1")
    sc2.compute_forces()
    assert list(sc2.history) == [key]


@pytest.mark.parametrize("ids", [(1, 2), (2, 1)])
def test_vertex_in_corner_region_continuous_counts_both_vertices(ids):
    # the continuous rule (docs/reference-dem.md): every vertex's closest-feature contact,
    # so a mutual corner-corner contact gives two identical contacts, like two parallel
    # edges give two: the price of a force that is continuous when features change
    sc, d = corner_scene(ids, "continuous")
    res = sc.compute_forces()
    assert len(res.raw_int) == 2
    u = np.array([1, 1]) / math.sqrt(2)
    assert np.allclose(res.force[0], 2 * KN * d * u, rtol=1e-9)
    f = res.raw_float
    assert np.allclose(f[0, :5], f[1, :5] * [1, 1, -1, -1, 1], rtol=1e-12, atol=1e-15)
    check_newton_and_torque(sc, res)


@pytest.mark.parametrize("rules", ["continuous", "v1"])
def test_parallel_edges_two_vertex_edge_contacts(rules):
    aA, aB, d, x0 = 1e-3, 2e-3, 1e-4, 0.004
    A, B = square(0.01, aA, "a"), square(0.03, aB, "b")
    sA = np.array([x0, 0.03 + 0.01 + aA + aB - d])
    sc = Scene([A, B], [0, 1], [sA, [0.0, 0.0]], 0.0, mu=0.0, rules=rules)
    res = sc.compute_forces()
    assert len(res.raw_int) == 2
    f = KN * d
    assert np.allclose(res.force[0], [0, 2 * f], rtol=1e-10, atol=1e-6)
    assert abs(res.torque[0]) < 1e-9 * f
    assert res.torque[1] == pytest.approx(-2 * x0 * f, rel=1e-9)
    ra = rows_of(res, 1)
    assert list(ra["vertex"]) == [0, 1] and set(ra["role"]) == {"active"}
    rb = rows_of(res, 2)
    assert list(rb["edge"]) == [2, 2] and set(rb["role"]) == {"passive"}
    check_newton_and_torque(sc, res)


@pytest.mark.parametrize("rules", ["continuous", "v1"])
def test_disk_on_polygon_face(rules):
    R, a, d = 0.02, 1e-3, 1e-4
    B = square(0.03, a, "b")
    c = np.array([0.01, 0.03 + a + R - d])
    sc = Scene([disk(R), B], [0, 1], [c, [0, 0]], 0.0, ids=[5, 2], mu=0.0, rules=rules)
    res = sc.compute_forces()
    assert len(res.raw_int) == 1
    assert np.allclose(res.force[0], [0, KN * d], rtol=1e-10, atol=1e-6)
    rd, rb = rows_of(res, 5)[0], rows_of(res, 2)[0]
    assert (rd["role"], rd["vertex"], rd["edge"]) == ("disk", 0, -1)
    assert (rb["role"], rb["vertex"], rb["edge"]) == ("passive", -1, 2)
    assert rd["py"] == pytest.approx(c[1] - (R - d / 2), abs=1e-15)


def test_disk_near_polygon_corner_single_contact_continuous():
    # within ~sqrt(2 (R + a) delta) of the corner, contact model v1 also counts the corner
    # vertex against the disk (a second contact); the continuous rule tests only the
    # disk's centre: the exact disk-spheropolygon overlap, one contact
    R, a, d = 0.02, 1e-3, 2e-4
    B = square(0.03, a, "b")
    c = np.array([0.0295, 0.03 + a + R - d])
    out = {}
    for rules in ("continuous", "v1"):
        sc = Scene([disk(R), B], [0, 1], [c, [0, 0]], 0.0, mu=0.0, rules=rules)
        res = sc.compute_forces()
        out[rules] = (len(res.raw_int), res.force[0].copy())
    assert out["continuous"][0] == 1
    assert np.allclose(out["continuous"][1], [0, KN * d], rtol=1e-10, atol=1e-6)
    assert out["v1"][0] == 2  # corner (0.03, 0.03) at 0.5 mm: double counted


def test_two_vertex_shape_faces():
    # a rounded segment: the edge reported is the one whose outer side holds the vertex
    a, d = 2e-3, 1e-4
    seg = make_shape("seg", [[-0.02, 0.0], [0.02, 0.0]], a)
    R = 0.01
    above = Scene([seg, disk(R)], [0, 1], [[0, 0], [0.005, a + R - d]], 0.0, mu=0.0)
    below = Scene([seg, disk(R)], [0, 1], [[0, 0], [0.005, -(a + R - d)]], 0.0, mu=0.0)
    ra, rb = above.compute_forces(), below.compute_forces()
    assert np.allclose(ra.force[1], [0, KN * d], rtol=1e-10, atol=1e-6)
    assert np.allclose(rb.force[1], [0, -KN * d], rtol=1e-10, atol=1e-6)
    # edge 0 goes (-x) -> (+x): its outer side (right of it) is below
    assert rows_of(ra, 1)[0]["edge"] == 1 and rows_of(rb, 1)[0]["edge"] == 0


def test_vertex_inside_core_is_an_error():
    sq = square(0.02, 1e-3)
    sc = Scene([sq, disk(0.01)], [0, 1], [[0, 0], [0.005, 0.01]], 0.0, ids=[4, 9])
    with pytest.raises(ContactError, match="particle 9 inside the core of particle 4"):
        sc.compute_forces()
    sc = Scene([sq, sq], [0, 1], [[0, 0], [0.035, 0.035]], 0.0, ids=[1, 2])
    with pytest.raises(ContactError, match="time step too large or kn too small"):
        sc.compute_forces()


def test_deep_vertex_inside_large_core_is_caught_without_overlap():
    # a vertex far inside a big core has delta < 0 against every edge: still an error
    big = square(0.1, 1e-3, "big")
    sc = Scene([big, disk(0.002)], [0, 1], [[0, 0], [0.0, 0.0]], 0.0, dt=1e-6)
    with pytest.raises(ContactError):
        sc.compute_forces()


def test_time_step_refused():
    with pytest.raises(ValueError, match="m_min"):
        Scene([disk(0.02)], [0], [[0, 0]], 0.0, dt=1e-4)
    Scene([disk(0.02)], [0], [[0, 0]], 0.0, dt=1e-4, dt_safety=1.0)


def test_large_overlap_counted_and_warned():
    # a square pressed 1.25 a into a wall (its core past the line, its centre not): two
    # vertex contacts beyond the sphero-radius, counted and warned (contact-model.md 6)
    h, a = 0.01, 1e-3
    sc = Scene([square(h, a)], [0], [[0.0, h + a - 1.25 * a]], 0.0, walls={"ylo": 0.0})
    with pytest.warns(RuntimeWarning, match="overlap beyond the sphero-radius"):
        sc.compute_forces()
    assert sc.n_large_overlap == 2 and sc.max_overlap_ratio == pytest.approx(1.25)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_centre_past_a_wall_is_an_error(backend):
    # contact-model.md 6: a centre with d <= 0 went through the wall (the plugin's fix bsem/wall
    # message); a disk's overlap beyond R always means this
    R = 0.02
    sc = Scene([disk(R)], [0], [[0.0, -0.005]], 0.0, walls={"ylo": 0.0}, ids=[7],
               backend=backend)
    with pytest.raises(ContactError, match=r"the centre of particle 7 \(0.0, -0.005\) is on "
                       r"the wrong side of the ylo wall at y = 0.0 at step 0: it went through "
                       r"\(time step too large or kn too small\) or started there") as e:
        sc.compute_forces()
    assert e.value.code == 4 and e.value.j == -3
    # the bar; and a crossing during a run, at the step where it happens
    sc = Scene([disk(R)], [0], [[0.0, 0.0]], 0.0, bar=dict(y=0.0, mass=1.0), backend=backend)
    with pytest.raises(ContactError, match="wrong side of the bar at y = 0.0 at step 0"):
        sc.compute_forces()
    sc = Scene([disk(R)], [0], [[0.0, R]], 0.0, velocity=[[0.0, -40.0]], walls={"ylo": 0.0},
               kn=1e5, dt=1e-4, dt_safety=10.0, backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ContactError, match=r"wrong side of the ylo wall at y = 0.0 at step 6:"):
            sc.run(100)
    assert sc.step_count == 5


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_disk_centre_inside_disk_is_an_error(backend):
    # contact-model.md 6: delta > min(R1, R2) between two disks (no core error can fire); the
    # smaller disk is named first, equal radii: the lower id
    sc = Scene([disk(0.02), disk(0.01)], [0, 1], [[0.0, 0.0], [0.019, 0.0]], 0.0, ids=[3, 5],
               backend=backend)
    with pytest.raises(ContactError, match=r"the centre of disk 5 is inside disk 3: time step "
                       r"too large or kn too small") as e:
        sc.compute_forces()
    assert e.value.code == 3
    sc = Scene([disk(0.02)] * 2, [0, 1], [[0.0, 0.0], [0.0199, 0.0]], 0.0, ids=[8, 2],
               backend=backend)
    with pytest.raises(ContactError, match="the centre of disk 2 is inside disk 8"):
        sc.compute_forces()
    # just below the limit (delta = 0.995 R): a force, no error; between disks the error
    # replaces the overlap warning
    sc = Scene([disk(0.02)] * 2, [0, 1], [[0.0, 0.0], [0.0201, 0.0]], 0.0, backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = sc.compute_forces()
    assert r.force[1, 0] == pytest.approx(KN * 0.0199, rel=1e-9)


def test_shape_index_one_based_and_ids():
    sc = Scene([disk(0.02), square(0.01, 1e-3)], [2, 1], [[0, 0], [1, 1]], 0.0, shape_base=1,
               ids=[10, 20])
    assert sc.is_disk.tolist() == [False, True]
    assert sc.index_of(20) == 1
    with pytest.raises(ValueError):
        Scene([disk(0.02)], [1], [[0, 0]], 0.0)
