"""The contact-load validation cases and their sample points (shared by the FEM and the BEM).

Paper parameters: G = 2 GPa, nu = 0.2, sphero-radius a = 1 mm, particle area 4 pi cm^2
(octagon core circumradius 19.997 mm; disk radius 20 mm), loads ~2.5e4 N/m, friction
coefficient mu = 0.5. Every case's forces balance exactly (force and moment about the
origin, solved for the last free components).

Sample points are placed by their depth below the true (rounded) boundary, in bands:
``deep`` (>= 5 mm), ``2-5mm``, ``0.5-2mm`` and ``boundary`` (:data:`BOUNDARY_DEPTH`
below it; stations closer than 1 mm along the boundary to a contact are left out there,
the point force being singular).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fem_contacts import Outline

__all__ = ["Contact", "Case", "CASES", "make_case", "sample_points", "BANDS",
           "SPHERO_RADIUS", "LOAD", "MU"]

SPHERO_RADIUS = 1e-3
LOAD = 2.5e4
MU = 0.5
OCTAGON_CIRCUMRADIUS = 0.019997198544  # core, area 4 pi cm^2 with a = 1 mm
DISK_RADIUS = 0.02
BANDS = ("deep", "2-5mm", "0.5-2mm", "boundary")
#: depth of the "boundary" band's points: 0.1 um (on the boundary to 1e-5 of an element;
#: inside the FEM's quadratic arcs, which leave the true circle by ~1e-8 m)
BOUNDARY_DEPTH = 1e-7


@dataclass
class Contact:
    """A contact: point on the true boundary, force on the particle (N/m), BEM role."""

    point: np.ndarray
    force: np.ndarray
    role: object          # "disk", ("passive", edge) or ("active", vertex)
    R_star: float         # Hertz effective radius of the contact


@dataclass
class Case:
    name: str
    title: str
    shape: object         # pybsem.Spheropolygon or pybsem.Disk (the BEM's shape)
    outline: Outline      # the true boundary (for the FEM and the depths)
    contacts: list

    @property
    def forces(self):
        return np.array([c.force for c in self.contacts])

    @property
    def points(self):
        return np.array([c.point for c in self.contacts])

    @property
    def roles(self):
        return [c.role for c in self.contacts]


def _octagon():
    ang = np.arange(8) * math.pi / 4 + math.pi / 8
    return OCTAGON_CIRCUMRADIUS * np.column_stack([np.cos(ang), np.sin(ang)])


def _edge_point(v, a, e, offset):
    """Point on dilated edge e, ``offset`` from its midpoint along the counter-clockwise
    tangent; the edge's inward unit normal and the tangent."""
    p, q = v[e], v[(e + 1) % len(v)]
    t = (q - p) / np.hypot(*(q - p))
    n_out = np.array([t[1], -t[0]])
    return 0.5 * (p + q) + a * n_out + offset * t, -n_out, t


def _balance(rows, free):
    """Solve the free components of (N, T) per contact for zero force and moment.

    rows: list of (point, inward normal, tangent, N or None, T or None); ``free`` names
    the (contact, "N"|"T") unknowns (three of them).
    """
    A = np.zeros((3, 3))
    rhs = np.zeros(3)
    for i, (x, n, t, N, T) in enumerate(rows):
        for comp, vec, val in (("N", n, N), ("T", t, T)):
            col = [x_ for x_ in (vec[0], vec[1], x[0] * vec[1] - x[1] * vec[0])]
            if (i, comp) in free:
                A[:, free.index((i, comp))] = col
            else:
                rhs -= val * np.asarray(col)
    sol = np.linalg.solve(A, rhs)
    out = []
    for i, (x, n, t, N, T) in enumerate(rows):
        N = sol[free.index((i, "N"))] if (i, "N") in free else N
        T = sol[free.index((i, "T"))] if (i, "T") in free else T
        if not (N > 0 and abs(T) <= MU * N):
            raise ValueError(f"case set-up: contact {i} gets N={N:.4g}, T={T:.4g} "
                             f"(needs N > 0, |T| <= {MU} N)")
        out.append(N * n + T * t)
    return out


def make_case(name):
    """Build one of :data:`CASES`."""
    import pybsem

    a, P = SPHERO_RADIUS, LOAD
    if name == "disk_four":
        R = DISK_RADIUS
        cs = []
        for ang, F in ((90, P), (270, P), (20, 0.6 * P), (200, 0.6 * P)):
            d = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
            cs.append(Contact(R * d, -F * d, "disk", R / 2))  # two equal disks
        return Case(name, "disk, two diametral pairs (P and 0.6 P, 70 deg apart)",
                    pybsem.Disk(R, n_elements=126), Outline.disk(R), cs)
    v = _octagon()
    shape = pybsem.Spheropolygon(v, a)
    outline = Outline.spheropolygon(v, a, rounded=True)
    if name == "brazilian_octagon":
        top, n1, _ = _edge_point(v, a, 1, 0.0)
        bot, n2, _ = _edge_point(v, a, 5, 0.0)
        cs = [Contact(top, P * n1, ("passive", 1), a), Contact(bot, P * n2, ("passive", 5), a)]
        return Case(name, "octagon, two opposite passive contacts on edge midpoints",
                    shape, outline, cs)
    if name == "three_passive":
        specs = [(1, 3e-3), (4, -4e-3), (6, 2.5e-3)]
        rows = []
        for k, (e, off) in enumerate(specs):
            x, n, t = _edge_point(v, a, e, off)
            rows.append((x, n, t, P if k == 0 else None, 0.3 * P if k == 0 else
                         (-0.1 * P if k == 1 else None)))
        forces = _balance(rows, [(1, "N"), (2, "N"), (2, "T")])
        cs = [Contact(r[0], f, ("passive", e), a) for r, f, (e, _) in zip(rows, forces, specs)]
        return Case(name, "octagon, three passive contacts off the edge midpoints, friction",
                    shape, outline, cs)
    if name == "active_corner":
        phi = math.radians(60.0)  # on the arc of vertex 1 (spans 45-90 deg), off its bisector
        d = np.array([math.cos(phi), math.sin(phi)])
        x0 = v[1] + a * d
        rows = [(x0, -d, np.array([-d[1], d[0]]), P, 0.1 * P)]
        for e, off in ((3, -2e-3), (5, 3e-3)):
            x, n, t = _edge_point(v, a, e, off)
            rows.append((x, n, t, None, 0.0 if e == 3 else None))
        forces = _balance(rows, [(1, "N"), (2, "N"), (2, "T")])
        cs = [Contact(rows[0][0], forces[0], ("active", 1), a)]
        cs += [Contact(r[0], f, ("passive", e), a)
               for r, f, e in zip(rows[1:], forces[1:], (3, 5))]
        return Case(name, "octagon, an active contact on a rounded vertex, two passive ones",
                    shape, outline, cs)
    raise ValueError(f"unknown case {name!r}; known: {', '.join(CASES)}")


CASES = ("brazilian_octagon", "three_passive", "active_corner", "disk_four")


def sample_points(case, spacing=3e-3, n_stations=48):
    """Sample points (m, 2), their band names and depths below the true boundary.

    Stations: ``n_stations`` evenly along the boundary plus +-1, 2, 4 mm (along the
    boundary) from every contact; inward offsets 0, 0.5, 1, 1.5 mm (boundary and 0.5-2 mm
    bands) and 2, 3, 4 mm (2-5 mm); the deep band is a ``spacing`` grid at depth >= 5 mm.
    """
    o = case.outline
    s0 = o.project(case.points)
    st = [np.arange(n_stations) * o.length / n_stations]
    st += [s0 + d for d in (-4e-3, -2e-3, -1e-3, 1e-3, 2e-3, 4e-3)]
    st = np.mod(np.concatenate(st), o.length)
    X, N, _ = o.frame(st)
    L = o.length
    gap = np.abs(np.mod(st[:, None] - s0[None, :] + 0.5 * L, L) - 0.5 * L).min(axis=1)
    pts = [X[gap > 0.99e-3] + BOUNDARY_DEPTH * N[gap > 0.99e-3]]
    for d in (0.5e-3, 1e-3, 1.5e-3, 2e-3, 3e-3, 4e-3):
        pts.append(X + d * N)
    R = float(np.max(np.hypot(*X.T)))
    g = np.arange(-R, R + spacing / 2, spacing)
    G = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    pts.append(G[o.depth(G) >= 5e-3])
    p = np.concatenate(pts)
    depth = o.depth(p)
    band = np.where(depth >= 5e-3, "deep", np.where(depth >= 2e-3 - 1e-12, "2-5mm",
                    np.where(depth >= 0.5e-3 - 1e-12, "0.5-2mm",
                             np.where(depth < 1e-6, "boundary", "other"))))
    keep = band != "other"
    return p[keep], band[keep], depth[keep]
