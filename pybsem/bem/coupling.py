"""Contact forces to boundary element tractions (paper sections 2.3.1-2.3.2).

Every force given here is the force acting **on** the particle, in its local frame (use
:func:`pybsem.frames.to_local` for dump rows, which are in the global frame). The rules,
exactly the paper's:

- ``"passive"`` (an edge ``e`` of this particle is pierced): the force goes entirely to the
  closest element of dilated edge ``e``: the element whose span contains the orthogonal
  projection of the contact point on the dilated edge (clamped to the edge).
  Without an edge index, ``e`` is the core edge closest to the contact point; a tie
  (distances within ``node_tol`` element lengths: a contact point in the corner wedge of
  a core vertex, where both adjacent edges are at the vertex's distance, or exactly on
  the vertex) shares the force equally between the tied edges, each half going to the
  closest element of its own dilated edge by the rule above.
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
  polygon's corners are not split across edges: the edge is given by the rule above
  (an edge index, else the closest edge, ties shared).

The traction on element ``k`` is ``t_k = (sum of forces assigned to k) / (l_k * thickness)``
(Pa), ``l_k`` the element length and ``thickness`` the particle's out-of-plane thickness
(1 m in the paper and by default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .boundary import Boundary, Disk, Spheropolygon, _as_points

__all__ = ["ElementLoads", "parse_roles", "assign_contacts", "contact_tractions", "PASSIVE",
           "ACTIVE", "DISK"]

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
    """Element (relative index) and split partner for positions u in element lengths.

    Returns ``(k, k2)``: ``k2 = -1`` unless u lies on an interior node of the edge
    (within tol), where the force splits equally between elements ``k`` and ``k2``.
    """
    j = np.rint(u)
    on = (j >= 1) & (j <= n_el - 1) & (np.abs(u - j) <= tol)
    k = np.clip(np.floor(u), 0, n_el - 1).astype(np.int64)
    k = np.where(on, j - 1, k).astype(np.int64)
    k2 = np.where(on, j, -1).astype(np.int64)
    return k, k2


def _edge_elements(boundary, e, p, tol):
    """Closest element(s) of dilated edges ``e`` (q,) to points ``p`` (q, 2)."""
    vs, ve = boundary.edge_starts[e], boundary.edge_ends[e]
    d = ve - vs
    L = np.hypot(d[:, 0], d[:, 1])
    off = boundary.edge_offsets[e]
    n_el = boundary.edge_offsets[e + 1] - off
    u = ((p - vs) * d).sum(1) / L / (L / n_el)
    k, k2 = _split(u, n_el, tol)
    return off + k, np.where(k2 >= 0, off + k2, -1)


def _closest_edges(shape, p, tol):
    """Closest core edge(s) of points ``p`` (q, 2) by the clamped projection.

    Returns ``(row, edge, weight)``: one entry per (point, edge) pair whose distance is
    within ``tol`` (m) of the point's smallest one, weighted ``1 / (number of tied
    edges)``.
    """
    dist = shape.edge_distances(p)
    tied = dist <= dist.min(axis=1, keepdims=True) + tol
    row, edge = np.nonzero(tied)
    w = 1.0 / tied.sum(axis=1)[row]
    return row, edge, w


def _disk_elements(boundary, p, tol):
    """Element(s) of a disk's boundary containing the polar angles of points p (q, 2)."""
    ang = boundary.shape.node_angles
    N = ang.size
    if np.any(np.hypot(p[:, 0], p[:, 1]) == 0.0):
        raise ValueError("a contact point at the disk centre has no polar angle")
    two_pi = 2 * np.pi
    phi = ang[0] + np.mod(np.arctan2(p[:, 1], p[:, 0]) - ang[0], two_pi)
    k = np.clip(np.searchsorted(ang, phi, side="right") - 1, 0, N - 1)
    lo = ang[k]
    hi = np.where(k + 1 < N, ang[np.minimum(k + 1, N - 1)], ang[0] + two_pi)
    span = hi - lo
    at_lo = phi - lo <= tol * span
    at_hi = ~at_lo & (hi - phi <= tol * span)
    k1 = np.where(at_lo, (k - 1) % N, k)
    k2 = np.where(at_lo, k, np.where(at_hi, (k + 1) % N, -1))
    return k1, k2


def _elements_of(target):
    """The :class:`Boundary` of a Boundary, a shape (its default boundary) or a solver."""
    if isinstance(target, Boundary):
        return target
    if isinstance(target, (Spheropolygon, Disk)):
        return target.boundary()
    b = getattr(target, "boundary", None)      # a StressSolver
    if isinstance(b, Boundary):
        return b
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
        and splits equally; a passive contact without an edge index whose distances to
        two (or more) core edges agree within ``node_tol`` element lengths splits
        equally between those edges.

    Returns
    -------
    ElementLoads
    """
    b = _elements_of(target)
    f = _as_points(forces, "forces")
    p = _as_points(at, "at")
    if f.shape != p.shape:
        raise ValueError(f"forces {f.shape} and contact points {p.shape} differ in shape")
    k = f.shape[0]
    kind, vertex, edge = parse_roles(roles, k, vertices, edges)
    shape = b.shape
    idx = np.arange(k)
    # parts: (contact, element, split partner or -1, force)
    parts = []
    if isinstance(shape, Disk):
        bad = np.nonzero(kind != DISK)[0]
        if bad.size:
            raise ValueError(f"contact {bad[0]}: a disk's contacts have role 'disk'")
        if k:
            k1, k2 = _disk_elements(b, p, node_tol)
            parts.append((idx, k1, k2, f))
    else:
        nv = shape.n_vertices
        bad = np.nonzero(kind == DISK)[0]
        if bad.size:
            raise ValueError(f"contact {bad[0]}: role 'disk' on a polygon (use 'active' or "
                             "'passive')")
        pas = np.nonzero(kind == PASSIVE)[0]
        act = np.nonzero(kind == ACTIVE)[0]
        if pas.size:
            e = edge[pas]
            out = np.nonzero(e >= nv)[0]
            if out.size:
                raise ValueError(f"contact {pas[out[0]]}: edge {e[out[0]]} out of range "
                                 f"0..{nv - 1}")
            given = pas[e >= 0]
            if given.size:
                k1, k2 = _edge_elements(b, edge[given], p[given], node_tol)
                parts.append((given, k1, k2, f[given]))
            miss = pas[e < 0]
            if miss.size:
                # closest core edge; a tie (a point in a vertex's corner wedge, or on the
                # bisector of two edges) shares the force equally among the tied edges
                row, ee, w = _closest_edges(shape, p[miss],
                                            node_tol * float(b.lengths.max()))
                c = miss[row]
                k1, k2 = _edge_elements(b, ee, p[c], node_tol)
                parts.append((c, k1, k2, w[:, None] * f[c]))
        if act.size:
            v = vertex[act]
            out = np.nonzero(v >= nv)[0]
            if out.size:
                raise ValueError(f"contact {act[out[0]]}: vertex {v[out[0]]} out of range "
                                 f"0..{nv - 1}")
            e1, e2 = (v - 1) % nv, v
            n1 = -shape.edge_normals[e1]
            n2 = -shape.edge_normals[e2]
            fa = f[act]
            det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
            c1 = (fa[:, 0] * n2[:, 1] - fa[:, 1] * n2[:, 0]) / det
            c2 = (n1[:, 0] * fa[:, 1] - n1[:, 1] * fa[:, 0]) / det
            for ee, c, nn in ((e1, c1, n1), (e2, c2, n2)):
                k1, k2 = _edge_elements(b, ee, p[act], node_tol)
                parts.append((act, k1, k2, c[:, None] * nn))
    if not parts:
        return ElementLoads(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64))
    con, els, frc = [], [], []
    for c, k1, k2, fv in parts:
        split = k2 >= 0
        w = np.where(split, 0.5, 1.0)[:, None]
        con += [c, c[split]]
        els += [k1, k2[split]]
        frc += [w * fv, 0.5 * fv[split]]
    con = np.concatenate(con)
    order = np.argsort(con, kind="stable")
    return ElementLoads(np.concatenate(els)[order].astype(np.int64),
                        np.concatenate(frc)[order], con[order].astype(np.int64))


def contact_tractions(target, forces, at, roles, vertices=None, edges=None,
                      thickness=1.0, node_tol=1e-9):
    """Per-element tractions (N, 2), Pa, from contact forces (paper 2.3.1).

    Parameters are those of :func:`assign_contacts`; ``thickness`` (m) is the particle's
    out-of-plane thickness (forces in N over a thickness give tractions in Pa). For a
    :class:`~pybsem.bem.solver.StressSolver` target its own ``thickness`` is the default.

    Returns
    -------
    (N, 2) ndarray
        ``sum(t * l) * thickness`` over the elements equals ``sum(forces)``.
    """
    b = _elements_of(target)
    loads = assign_contacts(b, forces, at, roles, vertices, edges, node_tol)
    return loads.dense(b, thickness)
