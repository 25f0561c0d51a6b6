"""Contact forces to element tractions (paper 2.3.1): force sums, node split, active
decomposition, disk polar-angle rule, role formats, frame transform."""

import math

import numpy as np
import pytest

from pybsem.bem import coupling
from pybsem.bem.boundary import Disk, Spheropolygon


def _hexagon(a=1e-3):
    ang = np.arange(6) * np.pi / 3 + 0.2
    return Spheropolygon(0.02 * np.c_[np.cos(ang), np.sin(ang)], a)


def _point_on_edge(shape, e, frac, out):
    v = shape.vertices
    A, B = v[e], v[(e + 1) % shape.n_vertices]
    return A + frac * (B - A) + out * shape.edge_normals[e]


def _point_at_vertex(shape, v, out):
    n1 = shape.edge_normals[(v - 1) % shape.n_vertices]
    n2 = shape.edge_normals[v]
    w = (n1 + n2) / np.linalg.norm(n1 + n2)
    return shape.vertices[v] + out * w


def test_assigned_tractions_add_up_to_the_forces():
    shape = _hexagon()
    b = shape.boundary()
    rng = np.random.default_rng(5)
    pts, frc, roles = [], [], []
    for i in range(12):
        f = rng.normal(size=2) * 1e4
        if i % 2:
            e = int(rng.integers(6))
            pts.append(_point_on_edge(shape, e, rng.uniform(0.05, 0.95), 7e-4))
            roles.append("passive")
        else:
            v = int(rng.integers(6))
            pts.append(_point_at_vertex(shape, v, 6e-4))
            roles.append(("active", v))
        frc.append(f)
    t = coupling.contact_tractions(b, frc, pts, roles)
    total = (t * b.lengths[:, None]).sum(axis=0)
    assert np.allclose(total, np.sum(frc, axis=0), rtol=1e-13, atol=1e-9)
    # and with a thickness
    t2 = coupling.contact_tractions(b, frc, pts, roles, thickness=0.5)
    assert np.allclose(t2, 2 * t)


def test_passive_goes_to_the_element_under_the_projection():
    shape = _hexagon()
    b = shape.boundary()
    e = 2
    off, n_el = b.edge_offsets[e], b.edge_offsets[e + 1] - b.edge_offsets[e]
    for frac in (0.01, 0.3, 0.77, 0.99):
        p = _point_on_edge(shape, e, frac, 5e-4)
        loads = coupling.assign_contacts(b, [[0.0, -1.0]], [p], "passive", edges=[e])
        assert loads.elements.size == 1
        k = loads.elements[0]
        assert off <= k < off + n_el and b.element_edge[k] == e
        # the contact point projects inside element k's span
        s = np.dot(p - b.starts[k], b.tangents[k])
        assert -1e-12 <= s <= b.lengths[k] + 1e-12
        assert np.allclose(loads.forces[0], [0.0, -1.0])


def test_passive_without_edge_uses_the_closest_edge():
    shape = _hexagon()
    b = shape.boundary()
    for e in range(6):
        p = _point_on_edge(shape, e, 0.4, 5e-4)
        a = coupling.assign_contacts(b, [[1.0, 2.0]], [p], ["passive"])
        c = coupling.assign_contacts(b, [[1.0, 2.0]], [p], ["passive"], edges=[e])
        assert np.array_equal(a.elements, c.elements)
        assert b.element_edge[a.elements[0]] == e


def test_node_split_equally():
    shape = _hexagon()
    b = shape.boundary()
    k = b.edge_offsets[1] + 3            # an element inside edge 1, not its first
    node = b.starts[k]
    p = node - 0.4e-3 * b.normals[k]     # on the node's normal line, inside the boundary
    loads = coupling.assign_contacts(b, [[3.0, -4.0]], [p], "passive", edges=[1])
    assert sorted(loads.elements.tolist()) == [k - 1, k]
    assert np.allclose(loads.forces, [[1.5, -2.0], [1.5, -2.0]])
    # disk: a contact at a node angle
    d = Disk(0.05, 300)
    bd = d.boundary()
    loads = coupling.assign_contacts(bd, [[0.0, -1.0]], [[0.0, 0.05]], "disk")
    assert sorted(loads.elements.tolist()) == [74, 75]   # pi/2 = node 75 of 300
    assert np.allclose(loads.forces, 0.5 * np.array([[0.0, -1.0]]))


def test_active_decomposition_on_the_inner_normals():
    shape = _hexagon()
    b = shape.boundary()
    v = 4
    p = _point_at_vertex(shape, v, 5e-4)
    f = np.array([-2.0e4, 0.7e4])
    loads = coupling.assign_contacts(b, [f], [p], [("active", v)])
    assert loads.elements.size == 2
    e1, e2 = (v - 1) % 6, v
    assert b.element_edge[loads.elements[0]] == e1 and b.element_edge[loads.elements[1]] == e2
    # the closest elements of the two edges are those meeting at the dilated vertex
    assert loads.elements[0] == b.edge_offsets[e1 + 1] - 1
    assert loads.elements[1] == b.edge_offsets[e2]
    n1, n2 = -shape.edge_normals[e1], -shape.edge_normals[e2]
    f1 = loads.forces[0] @ n1
    f2 = loads.forces[1] @ n2
    assert np.allclose(loads.forces[0], f1 * n1) and np.allclose(loads.forces[1], f2 * n2)
    assert np.allclose(f1 * n1 + f2 * n2, f)
    # a compressive contact force (pointing into the particle) has positive parts
    inward = -(shape.vertices[v] / np.linalg.norm(shape.vertices[v])) * 1e4
    loads = coupling.assign_contacts(b, [inward], [p], "active", vertices=[v])
    assert (loads.forces[0] @ n1) > 0 and (loads.forces[1] @ n2) > 0


def test_disk_by_polar_angle():
    d = Disk(0.05, 37, rotation=0.3)
    b = d.boundary()
    rng = np.random.default_rng(2)
    for phi in rng.uniform(-4, 4, 20):
        r = rng.uniform(0.01, 0.05)
        p = r * np.array([math.cos(phi), math.sin(phi)])
        loads = coupling.assign_contacts(b, [[1.0, 0.0]], [p], "disk")
        k = loads.elements[0]
        a0 = d.node_angles[k]
        a1 = d.node_angles[(k + 1) % 37] + (2 * np.pi if k == 36 else 0.0)
        x = a0 + np.mod(phi - a0, 2 * np.pi)
        assert a0 <= x <= a1
    with pytest.raises(ValueError, match="disk"):
        coupling.assign_contacts(b, [[1.0, 0.0]], [[0.05, 0.0]], "passive")


def test_role_formats_are_equivalent():
    shape = _hexagon()
    b = shape.boundary()
    p = [_point_at_vertex(shape, 1, 5e-4), _point_on_edge(shape, 3, 0.5, 5e-4)]
    f = [[1e3, -2e3], [-3e3, 1e3]]
    a = coupling.contact_tractions(b, f, p, [("active", 1), ("passive", 3)])
    c = coupling.contact_tractions(b, f, p, ["active", "passive"], vertices=[1, -1],
                                   edges=[-1, 3])
    d = coupling.contact_tractions(b, f, p, np.array(["active", "passive"]),
                                   vertices=np.array([1, -1]))
    assert np.array_equal(a, c) and np.array_equal(a, d)
    with pytest.raises(ValueError, match="vertex"):
        coupling.contact_tractions(b, f, p, ["active", "passive"])
    with pytest.raises(ValueError, match="unknown role"):
        coupling.contact_tractions(b, f, p, ["pushing", "passive"], vertices=[1, -1])
    with pytest.raises(ValueError, match="disk"):
        coupling.contact_tractions(b, f, p, "disk")
    with pytest.raises(ValueError, match="out of range"):
        coupling.contact_tractions(b, f, p, [("active", 9), "passive"])
