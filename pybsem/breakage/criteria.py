"""Breakage criteria: the characteristic stress of a particle (docs/breakage.md section 2).

Every criterion gives the Brazilian tensile stress 2F/(pi d t) for a disk of diameter d
between two opposite point forces F, so one strength means the same under all of them.
``bem``: sigma_1 of the converged BEM field (Hertz/Mindlin patches) maximised over the
points at depth >= the sphero-radius from the particle's boundary (the core; a disk: 0.05
R); ``bem-paper``: the paper's contact rule over its trusted region.

Public API::

    CRITERIA = ("bem", "bem-paper", "average", "octahedral", "max-force")
    BEM_CRITERIA = {"bem": "hertz", "bem-paper": "paper"}    # their load models
    BemEvaluator(shape, thickness, criterion="bem", grid=31, element_length=None)
        .bound(forces, at) -> float;  (forces, at, roles, vertices, edges) -> Criterion
        .many([(forces, at, roles, vertices, edges), ...]) -> [Criterion]  # one product
    love_weber(forces, at, area, thickness) -> (3,) sigma_xx, sigma_yy, sigma_xy   (eq. 4)
    characteristic_stress(criterion, forces, at, area, thickness, sigma=None, points=None)
        -> Criterion(value, point, normal)
    tensile_bound(forces, at, normals, area, thickness, delta, disk, c_poly) -> float  (eqs. 6, 7)
    outward_normals(vertices, points) -> (k, 2)    # the normals the bound needs
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import principal_stresses

__all__ = ["CRITERIA", "BEM_CRITERIA", "Criterion", "check_criterion", "love_weber",
           "characteristic_stress", "tensile_bound", "outward_normals", "BemEvaluator",
           "C_POLY", "C_POLY_OF", "DISK_DEPTH"]

CRITERIA = ("bem", "bem-paper", "average", "octahedral", "max-force")

#: the BEM criteria and their load models (breakage.md section 2): ``bem`` Hertz/Mindlin
#: patches, sigma_1 over the points at depth >= the sphero-radius (the core); ``bem-paper``
#: the paper's element assignment over the paper's trusted region
BEM_CRITERIA = {"bem": "hertz", "bem-paper": "paper"}

#: a disk's evaluated region under ``bem``: depth >= DISK_DEPTH R (the paper's a/R, the
#: sphero-radius of a disk's fragments)
DISK_DEPTH = 0.05

#: empirical factors of the polygon screening bound (breakage.md eq. 7, section 3), per
#: BEM criterion
C_POLY_OF = {"bem": 7.0, "bem-paper": 8.0}
C_POLY = C_POLY_OF["bem-paper"]


@dataclass(frozen=True)
class Criterion:
    """A criterion's verdict: ``value`` sigma_c (Pa), the crack ``point`` (2,) and the crack
    ``normal`` e_1 (2,, unit), in the frame of the input."""

    value: float
    point: np.ndarray
    normal: np.ndarray


def check_criterion(name: str) -> str:
    if name not in CRITERIA:
        raise ValueError(f"unknown breakage criterion {name!r} (use one of: {', '.join(CRITERIA)})")
    return name


def _contacts(forces, at):
    f = np.asarray(forces, dtype=float).reshape(-1, 2)
    x = np.asarray(at, dtype=float).reshape(-1, 2)
    if f.shape != x.shape:
        raise ValueError(f"forces {f.shape} and contact points {x.shape} differ in shape")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(x))):
        raise ValueError("contact forces and points must be finite")
    return f, x


def _positive(name, value):
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def love_weber(forces, at, area, thickness=1.0) -> np.ndarray:
    """Particle-average stress sigma_ij = 1/(A t) sum_c x_i^c f_j^c, symmetrised (eq. 4).

    ``forces`` (k, 2) act ON the particle at ``at`` (k, 2), relative to its centroid.
    Returns (sigma_xx, sigma_yy, sigma_xy), Pa.
    """
    f, x = _contacts(forces, at)
    v = _positive("area", area) * _positive("thickness", thickness)
    s = x.T @ f / v                                  # s[i, j] = sum x_i f_j / V
    return np.array([s[0, 0], s[1, 1], 0.5 * (s[0, 1] + s[1, 0])])


def _eig(sigma3):
    p = principal_stresses(np.asarray(sigma3, dtype=float).reshape(1, 3))[0]
    s1, s2, ang = float(p[0]), float(p[1]), float(p[2])
    return s1, s2, np.array([math.cos(ang), math.sin(ang)])


def characteristic_stress(criterion, forces, at, area, thickness=1.0, sigma=None,
                          points=None) -> Criterion:
    """sigma_c of a particle under ``criterion`` (breakage.md section 2) and its crack.

    ``forces``/``at`` as in :func:`love_weber`. ``bem`` needs ``sigma`` (m, 3) at the
    trusted ``points`` (m, 2) (same frame); the critical point is the point of largest
    sigma_1 and the crack normal the sigma_1 direction there. The other criteria crack
    through the centroid (the origin): ``average``/``octahedral`` normal to the average
    tensor's sigma_1, ``max-force`` along the largest force.
    """
    check_criterion(criterion)
    f, x = _contacts(forces, at)
    area = _positive("area", area)
    t = _positive("thickness", thickness)
    origin = np.zeros(2)
    if criterion in BEM_CRITERIA:
        if sigma is None or points is None:
            raise ValueError(f"criterion {criterion!r} needs the stress field: sigma= and points=")
        s = np.asarray(sigma, dtype=float).reshape(-1, 3)
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if s.shape[0] != p.shape[0] or s.shape[0] == 0:
            raise ValueError(f"sigma {s.shape} and points {p.shape}: need one tensor per point")
        pr = principal_stresses(s)
        ok = np.isfinite(pr[:, 0])
        if not ok.any():
            raise ValueError(f"criterion {criterion!r}: no finite stress value")
        k = int(np.flatnonzero(ok)[np.argmax(pr[ok, 0])])
        return Criterion(float(pr[k, 0]), p[k].copy(),
                         np.array([math.cos(pr[k, 2]), math.sin(pr[k, 2])]))
    if criterion == "max-force":
        if f.shape[0] == 0:
            return Criterion(0.0, origin, np.array([1.0, 0.0]))
        mag = np.hypot(f[:, 0], f[:, 1])
        k = int(np.argmax(mag))
        d = math.sqrt(4.0 * area / math.pi)
        u = f[k] / mag[k] if mag[k] > 0 else np.array([0.0, 1.0])
        return Criterion(2.0 * float(mag[k]) / (math.pi * d * t), origin, np.array([-u[1], u[0]]))
    s1, s2, e1 = _eig(love_weber(f, x, area, t))
    if criterion == "average":
        return Criterion(-0.5 * s2, origin, e1)
    tau_oct = math.sqrt((s1 - s2) ** 2 + s2 * s2 + s1 * s1) / 3.0       # s3 = 0
    return Criterion(3.0 * tau_oct / (2.0 * math.sqrt(2.0)), origin, e1)


def tensile_bound(forces, at, normals, area, thickness=1.0, delta=None, disk=False,
                  c_poly=C_POLY) -> float:
    """Upper bound of sigma_1 over the trusted region (breakage.md eqs. 6 and 7).

    B = c [(1/(pi d t)) sum_c N_c + (1/(pi delta t)) sum_c |T_c|], with N_c = max(0, -f.n)
    and T_c = f x n the parts of each force across and along the outward normal ``normals``
    (k, 2) at the contact; d = sqrt(4A/pi). ``disk=True``: c = 1, proved for a disk of
    diameter d (eq. 6); else c = ``c_poly`` (empirical, eq. 7). ``delta`` (m): the distance
    of the evaluated points from the loaded boundary (the sphero-radius for a polygon).
    """
    f, _ = _contacts(forces, at)
    n = np.asarray(normals, dtype=float).reshape(-1, 2)
    if n.shape != f.shape:
        raise ValueError(f"normals {n.shape} and forces {f.shape} differ in shape")
    t = _positive("thickness", thickness)
    d = math.sqrt(4.0 * _positive("area", area) / math.pi)
    delta = _positive("delta", delta)
    n = n / np.hypot(n[:, 0], n[:, 1])[:, None]
    fn = f[:, 0] * n[:, 0] + f[:, 1] * n[:, 1]
    ft = f[:, 0] * n[:, 1] - f[:, 1] * n[:, 0]
    c = 1.0 if disk else float(c_poly)
    return c * (float(np.sum(np.maximum(0.0, -fn))) / (math.pi * d * t)
                + float(np.sum(np.abs(ft))) / (math.pi * delta * t))


def outward_normals(vertices, points) -> np.ndarray:
    """Unit outward normals (k, 2) of a spheropolygon at contact ``points`` (k, 2), local
    frame: the direction from the closest point of the core (``vertices`` (n, 2), a disk's
    single vertex) to each point. For the screening bound's N_c and T_c."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if v.shape[0] == 1:
        d = p - v[0]
    else:
        a, b = v, np.roll(v, -1, axis=0)
        e = b - a
        t = np.clip(np.einsum("kmj,mj->km", p[:, None, :] - a[None], e) / np.sum(e * e, 1),
                    0.0, 1.0)
        foot = a[None] + t[..., None] * e[None]                      # (k, n, 2)
        dist = np.hypot(p[:, None, 0] - foot[..., 0], p[:, None, 1] - foot[..., 1])
        near = foot[np.arange(p.shape[0]), np.argmin(dist, axis=1)]
        d = p - near
    r = np.hypot(d[:, 0], d[:, 1])
    if np.any(r == 0.0):
        raise ValueError("a contact point on the core boundary has no outward normal")
    return d / r[:, None]


def _per_contact(roles, k):
    """``roles`` as a list of k (one string for all, or one per contact)."""
    out = [roles] * k if isinstance(roles, str) else list(roles)
    if len(out) != k:
        raise ValueError(f"{len(out)} roles for {k} contacts")
    return out


def _polygon_ring(vertices, spacing):
    """Points along a closed polygon (n, 2) at most ``spacing`` apart, its vertices included."""
    v = np.asarray(vertices, dtype=float)
    out = []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        k = max(1, int(math.ceil(math.hypot(*(b - a)) / spacing)))
        out.append(a + np.linspace(0.0, 1.0, k, endpoint=False)[:, None] * (b - a))
    return np.vstack(out)


class BemEvaluator:
    """The ``bem`` / ``bem-paper`` criterion of one shape (breakage.md sections 2, 3).

    ``shape`` a :class:`pybsem.shapes.Shape` (local frame, centred), ``thickness`` t (m),
    ``grid`` points per bounding diameter of the coarse sampling, ``element_length`` the
    BEM's (None: the solver's rule). ``bem``: Hertz/Mindlin patches (``load_model="hertz"``,
    the solver's ``mu`` and ``R_star`` defaults), sigma_1 maximised over the region at depth
    >= ``depth`` from the particle's boundary: the core polygon of a spheropolygon (depth =
    its sphero-radius a), the disk ``r <= (1 - DISK_DEPTH) R`` of a disk. The sampling: a
    grid, the region's boundary at half the grid spacing, then around the largest value a
    grid of a quarter spacing and the boundary at a sixteenth (one refinement).
    ``bem-paper``: the paper's rule over the paper's trusted region, the grid only.

    ``ev.bound(forces, at)``: the screening bound (eq. 6 for a disk, eq. 7 with
    ``C_POLY_OF[criterion]``); ``ev(forces, at, roles, vertices, edges)`` the
    :class:`Criterion`; ``ev.many(loads)`` those of several particles of this shape, their
    coarse points in one product. ``ev.solver``, ``ev.points`` (the coarse points),
    ``ev.depth``.
    """

    def __init__(self, shape, thickness=1.0, criterion="bem", grid=31, element_length=None,
                 refine=True, **solver_options):
        from ..bem.boundary import Disk, Spheropolygon
        from ..bem.solver import StressSolver

        if criterion not in BEM_CRITERIA:
            raise ValueError(f"BemEvaluator: criterion must be one of {', '.join(BEM_CRITERIA)}"
                             f", got {criterion!r}")
        self.criterion, self.shape = criterion, shape
        self.t = _positive("thickness", thickness)
        body = (Disk(shape.sphero_radius) if shape.is_disk
                else Spheropolygon(shape.vertices, shape.sphero_radius))
        self.solver = StressSolver(body, thickness=self.t, warn_imbalance=None,
                                   load_model=BEM_CRITERIA[criterion],
                                   element_length=element_length, **solver_options)
        rb = shape.bounding_radius
        self.spacing = 2.0 * rb / (int(grid) - 1)
        g = np.linspace(-rb, rb, int(grid))
        pts = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
        self.refine = bool(refine) and criterion == "bem"
        if criterion == "bem-paper":
            self.depth = (0.5 * self.solver.element_length if shape.is_disk
                          else shape.sphero_radius)
            self.points = pts[self.solver.trusted(pts)]
            return
        R = shape.sphero_radius
        self.depth = DISK_DEPTH * R if shape.is_disk else R
        self.points = np.vstack([pts[self.in_region(pts)], self._ring(0.5 * self.spacing)])

    def in_region(self, points):
        """Bool mask: at depth >= ``depth`` from the particle's boundary (boundary included)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.shape.is_disk:
            return np.hypot(p[:, 0], p[:, 1]) <= (self.shape.sphero_radius - self.depth) * (
                1 + 1e-12)
        return self.solver.shape.in_core(p)

    def _ring(self, spacing):
        if self.shape.is_disk:
            r = self.shape.sphero_radius - self.depth
            n = max(8, int(math.ceil(2 * math.pi * r / spacing)))
            ang = 2 * math.pi * np.arange(n) / n
            return r * np.column_stack([np.cos(ang), np.sin(ang)])
        return _polygon_ring(self.shape.vertices, spacing)

    def bound(self, forces, at) -> float:
        """The screening bound B >= sigma_c (eq. 6 for a disk, eq. 7 for a polygon)."""
        normals = outward_normals(self.shape.vertices, at)
        return tensile_bound(forces, at, normals, self.shape.area, self.t, delta=self.depth,
                             disk=self.shape.is_disk, c_poly=C_POLY_OF[self.criterion])

    def _max(self, pts, forces, at, roles, vertices, edges):
        sig = self.solver.stress(pts, forces=forces, at=at, roles=roles, vertices=vertices,
                                 edges=edges)
        return characteristic_stress(self.criterion, forces, at, self.shape.area, self.t,
                                     sigma=sig, points=pts)

    def __call__(self, forces, at, roles, vertices=None, edges=None) -> Criterion:
        best = self._max(self.points, forces, at, roles, vertices, edges)
        return self._refined(best, forces, at, roles, vertices, edges)

    def many(self, loads) -> list:
        """The :class:`Criterion` of several particles of this shape: ``loads`` a list of
        ``(forces, at, roles, vertices, edges)`` as in a call (``roles`` one per contact,
        ``vertices``/``edges`` arrays or None). The coarse points of all of them come from
        one :meth:`~pybsem.bem.solver.StressSolver.stress_many` product, the refinement
        around each one's critical point from its own call: equal to ``[ev(*load) for
        load in loads]`` to rounding (tests/test_crush_batch.py)."""
        if not loads:
            return []
        f = [np.asarray(ld[0], dtype=float).reshape(-1, 2) for ld in loads]
        x = [np.asarray(ld[1], dtype=float).reshape(-1, 2) for ld in loads]
        n = [fi.shape[0] for fi in f]
        if min(n) == 0:
            raise ValueError("BemEvaluator.many: every particle needs a contact")
        roles = [r for ld, k in zip(loads, n) for r in _per_contact(ld[2], k)]

        def column(j):
            return np.concatenate([np.full(k, -1, np.int64) if ld[j] is None
                                   else np.asarray(ld[j], dtype=np.int64).reshape(-1)
                                   for ld, k in zip(loads, n)])

        pid = np.repeat(np.arange(len(loads)), n)
        sig = self.solver.stress_many(self.points, forces=np.vstack(f), at=np.vstack(x),
                                      roles=roles, vertices=column(3), edges=column(4),
                                      particle=pid, n_particles=len(loads))
        out = []
        for i, ld in enumerate(loads):
            best = characteristic_stress(self.criterion, f[i], x[i], self.shape.area, self.t,
                                         sigma=sig[i], points=self.points)
            out.append(self._refined(best, *ld))
        return out

    def _refined(self, best, forces, at, roles, vertices, edges) -> Criterion:
        """The coarse verdict ``best`` refined around its critical point (``bem``)."""
        if not self.refine:
            return best
        s = 0.25 * self.spacing
        g = np.arange(-4, 5) * s
        local = best.point + np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
        ring = self._ring(s / 4.0)
        near = ring[np.hypot(*(ring - best.point).T) <= self.spacing]
        fine = np.vstack([local[self.in_region(local)], near])
        if fine.shape[0] == 0:
            return best
        other = self._max(fine, forces, at, roles, vertices, edges)
        return other if other.value > best.value else best
