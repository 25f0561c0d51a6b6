"""Contact forces to boundary element tractions (paper sections 2.3.1-2.3.2).

Every force given here is the force acting **on** the particle, in its local frame (use
:func:`to_local` for dump rows, which are in the global frame). The rules, exactly the
paper's:

- ``"passive"`` (an edge ``e`` of this particle is pierced): the force goes entirely to the
  closest element of dilated edge ``e``: the element whose span contains the orthogonal
  projection of the contact point on the dilated edge (clamped to the edge).
  Without an edge index, ``e`` is the core edge closest to the contact point.
- ``("active", v)`` (vertex ``v`` of this particle pierces the other's edge): the force is
  decomposed on the inner unit normals ``n1``, ``n2`` of the two core edges meeting at
  ``v`` (edges ``v-1`` and ``v``), ``f = f1 n1 + f2 n2``, and each part goes to the
  closest element of its own dilated edge.

  Sign: the paper writes ``-f = f_i n1 + f_j n2`` with ``f`` the force on the *passive*
  particle, so ``-f`` is the force on the active one. Here the force given is already the
  force on this (active) particle, so it is decomposed as it is. Either way the assigned
  element forces add up to the force on the particle (a compressive contact gives
  ``f1, f2 > 0``: tractions along the inner normals, i.e. compression).
- ``"disk"``: the element whose polar-angle span (about the disk centre) contains the
  contact point's polar angle.
- A contact point on a node between two elements of the same edge (within
  ``node_tol`` of an element length, or of the angular span for a disk) splits its force
  (or its part of the force) equally between the two elements. Nodes at a dilated
  polygon's corners are not split across edges: the edge is given by the rule above.

The traction on element ``k`` is ``t_k = (sum of forces assigned to k) / (l_k * thickness)``
(Pa), ``l_k`` the element length and ``thickness`` the particle's out-of-plane thickness
(1 m in the paper and by default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Boundary, Disk, _as_points

__all__ = ["ElementLoads", "parse_roles", "assign_contacts", "contact_tractions",
           "to_local", "PASSIVE", "ACTIVE", "DISK"]

PASSIVE, ACTIVE, DISK = 0, 1, 2
_NAMES = {"passive": PASSIVE, "active": ACTIVE, "disk": DISK}


@dataclass
class ElementLoads:
    """Contact forces assigned to boundary elements (a sparse traction).

    Attributes
    ----------
    elements : (q,) ndarray of int
        Element index of each entry (an element may appear more than once).
    forces : (q, 2) ndarray
        Force on the element, N (divide by ``length * thickness`` for the traction).
    contact : (q,) ndarray of int
        The contact each entry came from.
    """
    elements: np.ndarray
    forces: np.ndarray
    contact: np.ndarray

    def dense(self, boundary, thickness=1.0):
        """Per-element traction (N, 2), Pa."""
        t = np.zeros((boundary.n_elements, 2))
        np.add.at(t, self.elements, self.forces)
        return t / (boundary.lengths[:, None] * thickness)


def parse_roles(roles, k, vertices=None, edges=None):
    """Normalise contact roles.

    Parameters
    ----------
    roles : str or sequence
        One role for all contacts (``"disk"``, ``"passive"``, ``"active"``) or one per
        contact: ``"passive"``, ``"active"``, ``"disk"``, ``("active", v)`` or
        ``("passive", e)``.
    k : int
        Number of contacts.
    vertices : array_like of int, optional
        Vertex index of each contact (used for ``"active"`` rows given as plain strings;
        -1 otherwise), as in the dump's ``vertex`` column.
    edges : array_like of int, optional
        Edge index of each ``"passive"`` row (-1: use the closest edge), as in the dump's
        ``edge`` column.

    Returns
    -------
    kind, vertex, edge : (k,) ndarrays of int
    """
    kind = np.empty(k, np.int64)
    vertex = np.full(k, -1, np.int64)
    edge = np.full(k, -1, np.int64)
    if isinstance(roles, str):
        roles = [roles] * k
    roles = list(roles)
    if len(roles) != k:
        raise ValueError(f"{len(roles)} roles for {k} contacts")
    for i, r in enumerate(roles):
        if isinstance(r, (tuple, list)):
            if len(r) != 2:
                raise ValueError(f"contact {i}: role {r!r} is not (name, index)")
            name, idx = r
            name = str(name)
            if name not in ("active", "passive"):
                raise ValueError(f"contact {i}: role {r!r}: only 'active' and 'passive' "
                                 "take an index")
            kind[i] = _NAMES[name]
            (vertex if name == "active" else edge)[i] = int(idx)
        else:
            name = str(r).strip().lower()
            if name not in _NAMES:
                raise ValueError(f"contact {i}: unknown role {r!r} "
                                 "(use 'passive', ('active', vertex) or 'disk')")
            kind[i] = _NAMES[name]
    if vertices is not None:
        v = np.asarray(vertices, np.int64).reshape(-1)
        if v.size != k:
            raise ValueError(f"{v.size} vertices for {k} contacts")
        use = (kind == ACTIVE) & (vertex < 0)
        vertex[use] = v[use]
    if edges is not None:
        e = np.asarray(edges, np.int64).reshape(-1)
        if e.size != k:
            raise ValueError(f"{e.size} edges for {k} contacts")
        use = (kind == PASSIVE) & (edge < 0)
        edge[use] = e[use]
    bad = np.nonzero((kind == ACTIVE) & (vertex < 0))[0]
    if bad.size:
        raise ValueError(f"contact {bad[0]}: an 'active' contact needs its vertex index "
                         "(role ('active', v) or vertices=)")
    return kind, vertex, edge


def _split(u, n_el, tol):
    """Elements (list) and weights for a position u (in element lengths) on an edge."""
    j = int(np.rint(u))
    if 1 <= j <= n_el - 1 and abs(u - j) <= tol:
        return (j - 1, j), (0.5, 0.5)
    return (min(max(int(np.floor(u)), 0), n_el - 1),), (1.0,)


def _edge_elements(boundary, e, p, tol):
    vs, ve = boundary.edge_starts[e], boundary.edge_ends[e]
    d = ve - vs
    L = float(np.hypot(*d))
    off = int(boundary.edge_offsets[e])
    n_el = int(boundary.edge_offsets[e + 1]) - off
    u = float(np.dot(p - vs, d)) / L / (L / n_el)
    loc, w = _split(u, n_el, tol)
    return [off + i for i in loc], w


def _disk_elements(boundary, p, tol):
    ang = boundary.shape.node_angles
    N = ang.size
    r = float(np.hypot(*p))
    if r == 0.0:
        raise ValueError("a contact point at the disk centre has no polar angle")
    two_pi = 2 * np.pi
    phi = ang[0] + np.mod(np.arctan2(p[1], p[0]) - ang[0], two_pi)
    k = int(np.searchsorted(ang, phi, side="right") - 1)
    k = min(max(k, 0), N - 1)
    lo = ang[k]
    hi = ang[k + 1] if k + 1 < N else ang[0] + two_pi
    span = hi - lo
    if phi - lo <= tol * span:
        return [(k - 1) % N, k], (0.5, 0.5)
    if hi - phi <= tol * span:
        return [k, (k + 1) % N], (0.5, 0.5)
    return [k], (1.0,)


def _boundary_of(target):
    if isinstance(target, Boundary):
        return target
    b = getattr(target, "boundary", None)
    if isinstance(b, Boundary):
        return b
    if hasattr(target, "boundary") and callable(target.boundary):
        return target.boundary()
    raise TypeError("target must be a StressSolver, a Boundary or a shape")


def assign_contacts(target, forces, at, roles, vertices=None, edges=None, node_tol=1e-9):
    """Assign contact forces to boundary elements (paper 2.3.1).

    Parameters
    ----------
    target : StressSolver, Boundary, Spheropolygon or Disk
        Whose boundary elements receive the forces (a shape uses its default boundary).
    forces : (k, 2) array_like
        Contact forces acting on the particle, local frame, N.
    at : (k, 2) array_like
        Contact points, local frame, m.
    roles, vertices, edges
        See :func:`parse_roles`.
    node_tol : float, optional
        A contact within ``node_tol`` element lengths of an element node is "on the node"
        and splits equally.

    Returns
    -------
    ElementLoads
    """
    b = _boundary_of(target)
    f = _as_points(forces, "forces")
    p = _as_points(at, "at")
    if f.shape != p.shape:
        raise ValueError(f"forces {f.shape} and contact points {p.shape} differ in shape")
    k = f.shape[0]
    kind, vertex, edge = parse_roles(roles, k, vertices, edges)
    shape = b.shape
    is_disk = isinstance(shape, Disk)
    els, frc, con = [], [], []
    if not is_disk:
        nv = shape.n_vertices
        missing = np.nonzero((kind == PASSIVE) & (edge < 0))[0]
        if missing.size:
            edge[missing] = shape.closest_edge(p[missing])
    for i in range(k):
        if is_disk:
            if kind[i] != DISK:
                raise ValueError(f"contact {i}: a disk's contacts have role 'disk'")
            idx, w = _disk_elements(b, p[i], node_tol)
            parts = [(idx, w, f[i])]
        elif kind[i] == DISK:
            raise ValueError(f"contact {i}: role 'disk' on a polygon (use 'active' or "
                             "'passive')")
        elif kind[i] == PASSIVE:
            e = int(edge[i])
            if not 0 <= e < nv:
                raise ValueError(f"contact {i}: edge {e} out of range 0..{nv - 1}")
            idx, w = _edge_elements(b, e, p[i], node_tol)
            parts = [(idx, w, f[i])]
        else:
            v = int(vertex[i])
            if not 0 <= v < nv:
                raise ValueError(f"contact {i}: vertex {v} out of range 0..{nv - 1}")
            e1, e2 = (v - 1) % nv, v
            n1 = -shape.edge_normals[e1]
            n2 = -shape.edge_normals[e2]
            det = n1[0] * n2[1] - n1[1] * n2[0]
            c1 = (f[i, 0] * n2[1] - f[i, 1] * n2[0]) / det
            c2 = (n1[0] * f[i, 1] - n1[1] * f[i, 0]) / det
            parts = []
            for e, c, nn in ((e1, c1, n1), (e2, c2, n2)):
                idx, w = _edge_elements(b, e, p[i], node_tol)
                parts.append((idx, w, c * nn))
        for idx, w, fv in parts:
            for j, wj in zip(idx, w):
                els.append(j)
                frc.append(wj * fv)
                con.append(i)
    if not els:
        return ElementLoads(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64))
    return ElementLoads(np.asarray(els, np.int64), np.asarray(frc, float),
                        np.asarray(con, np.int64))


def contact_tractions(target, forces, at, roles, vertices=None, edges=None,
                      thickness=1.0, node_tol=1e-9):
    """Per-element tractions (N, 2), Pa, from contact forces (paper 2.3.1).

    Parameters are those of :func:`assign_contacts`; ``thickness`` (m) is the particle's
    out-of-plane thickness (forces in N over a thickness give tractions in Pa). For a
    :class:`~pybsem.solver.StressSolver` target its own ``thickness`` is the default.

    Returns
    -------
    (N, 2) ndarray
        ``sum(t * l) * thickness`` over the elements equals ``sum(forces)``.
    """
    b = _boundary_of(target)
    loads = assign_contacts(b, forces, at, roles, vertices, edges, node_tol)
    return loads.dense(b, thickness)


def to_local(points, forces, position, theta):
    """Global contact points and forces to a particle's local frame.

    Parameters
    ----------
    points, forces : (k, 2) array_like
        Global contact points (m) and forces (N).
    position : (2,) array_like
        The particle's centroid, m.
    theta : float
        Orientation, rad (local to global: ``X = s + R(theta) x``).

    Returns
    -------
    points_local, forces_local : (k, 2) ndarrays
    """
    c, s = np.cos(theta), np.sin(theta)
    Rt = np.array([[c, s], [-s, c]])          # R(theta)^T
    p = np.atleast_2d(np.asarray(points, float)) - np.asarray(position, float)[None, :]
    f = np.atleast_2d(np.asarray(forces, float))
    return p @ Rt.T, f @ Rt.T
