"""Finite element reference for a spheropolygon (or disk) under contact loads: P4 triangles.

Independent of the BEM code (it shares no geometry or load routine with :mod:`pybsem`).
Plane strain, scikit-fem ``ElementTriP4`` (quartic) displacements on an isoparametric
quadratic ``MeshTri2`` from ``triangle`` whose boundary edge midpoints are moved onto the
true boundary:

- ``Outline``: the boundary by arclength ``s`` (counter-clockwise). A spheropolygon
  itself (the Minkowski sum of the core polygon and a disk of radius ``a``: straight edges
  offset by ``a`` joined by arcs of radius ``a`` at the vertices); a polygon (e.g. the
  sharp-cornered dilated polygon the paper's BEM discretises); a disk (one arc).
- ``Patch``: a contact load as a boundary traction over ``|s - s0| <= b`` (``u = s - s0``),
  a Hertz-shaped normal pressure ``p(u) = p0 sqrt(1 - u^2/b^2)``, ``p0 = 2 F_n / (pi b)``
  and a tangential traction ``q(u)``: proportional to ``p`` (``mu=None``), or
  Cattaneo-Mindlin with friction coefficient ``mu`` (full slip ``q = mu p`` when
  ``|F_t| = mu F_n``, else a stick zone ``|u| < c = b sqrt(1 - |F_t| / (mu F_n))`` where
  ``q = mu p - mu p0 (c/b) sqrt(1 - u^2/c^2)``). ``F_n``, ``F_t`` are the force's
  components on the inward normal ``n0`` and the tangent ``t0`` at ``s0``; the traction is
  ``p(u) n0 + q(u) t0`` (fixed directions: for ``b`` much smaller than the boundary's
  radius of curvature this is the contact traction, and its resultant is exactly the force).
  ``profile="uniform"``: the traction ``F / (2 b)`` over the patch instead (a constant
  boundary element's load, to give the FEM exactly the loads of the paper's rule).
  A "point-like" load is a patch with ``b`` much smaller than every distance of interest:
  it differs from a point force by ``O((b / r)^2)`` at distance ``r``.
- The mesh has nodes at ``s0``, ``s0 +- b`` (and ``+- c``), a boundary spacing of ``b /
  n_patch`` inside a patch, and an element size growing linearly away from each patch
  (``h(x) = min(h, h_patch + grading * distance)``), the same size function for the
  boundary nodes and (by ``triangle``'s area refinement) the triangles.
- Loads: the patch traction integrated with ``intorder`` Gauss points per facet, each
  patch's numerical normal and tangential resultants rescaled to the exact ``F_n``,
  ``F_t``. Pure traction problem: rigid modes removed by fixing (u_x, u_y) at the node
  nearest the centroid and u_x at the topmost node; the imbalance of the load vector
  (force and moment, from the discrete rigid modes) and the reactions are reported.

Point location and stress evaluation are those of :class:`pybsem.validate.fem.ElasticFEM`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .fem import ElasticFEM

__all__ = ["Outline", "Patch", "ContactFEM", "hertz_half_width", "contact_mesh", "flamant",
           "patch_effect"]


def hertz_half_width(P: float, R_star: float, shear_modulus: float, poisson: float) -> float:
    """Hertz line-contact half-width ``b = sqrt(4 P R* / (pi E*))``, both bodies alike.

    ``1/E* = 2 (1 - nu^2) / E``, ``E = 2 G (1 + nu)``; ``P`` per unit thickness (N/m).
    """
    E = 2.0 * shear_modulus * (1.0 + poisson)
    E_star = E / (2.0 * (1.0 - poisson ** 2))
    return math.sqrt(4.0 * P * R_star / (math.pi * E_star))


class Outline:
    """A closed convex boundary by arclength: straight segments and circular arcs.

    Build with :meth:`spheropolygon` (``rounded=True``: the true spheropolygon,
    ``False``: its sharp dilated polygon) or :meth:`disk`.
    """

    def __init__(self, segments, kind):
        self.segments = segments  # ("line", p0, p1) or ("arc", centre, radius, th0, dth)
        self.kind = kind
        lengths = [np.hypot(*(s[2] - s[1])) if s[0] == "line" else s[2] * s[4]
                   for s in segments]
        self.starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        self.lengths = np.asarray(lengths)
        self.length = float(np.sum(lengths))

    @classmethod
    def spheropolygon(cls, vertices, sphero_radius, rounded=True):
        v = np.asarray(vertices, dtype=float)
        a = float(sphero_radius)
        e = np.roll(v, -1, axis=0) - v
        t = e / np.hypot(e[:, 0], e[:, 1])[:, None]
        n = np.column_stack([t[:, 1], -t[:, 0]])  # outward normals (counter-clockwise core)
        segs = []
        k = len(v)
        if rounded:
            for i in range(k):
                j = (i + 1) % k
                segs.append(("line", v[i] + a * n[i], v[j] + a * n[i]))
                th0 = math.atan2(n[i, 1], n[i, 0])
                dth = (math.atan2(n[j, 1], n[j, 0]) - th0) % (2 * math.pi)
                segs.append(("arc", v[j].copy(), a, th0, dth))
        else:
            n1 = np.roll(n, 1, axis=0)
            return cls.polygon(v + a * (n1 + n) / (1.0 + (n1 * n).sum(1))[:, None])
        out = cls(segs, "rounded")
        out.core, out.sphero_radius, out.normals = v, a, n
        return out

    @classmethod
    def polygon(cls, corners):
        """A convex polygon (counter-clockwise corners): the dilated polygon of a
        spheropolygon, or a BEM boundary's polygon."""
        c = np.asarray(corners, dtype=float)
        e = np.roll(c, -1, axis=0) - c
        t = e / np.hypot(e[:, 0], e[:, 1])[:, None]
        out = cls([("line", c[i], c[(i + 1) % len(c)]) for i in range(len(c))], "polygon")
        out.core, out.sphero_radius = c, 0.0
        out.normals = np.column_stack([t[:, 1], -t[:, 0]])
        return out

    @classmethod
    def disk(cls, radius):
        out = cls([("arc", np.zeros(2), float(radius), -0.5 * math.pi, 2 * math.pi)], "disk")
        out.core, out.sphero_radius, out.normals = np.zeros((1, 2)), float(radius), None
        return out

    # -- evaluation -----------------------------------------------------------------------
    def _locate(self, s):
        s = np.mod(np.asarray(s, dtype=float), self.length)
        i = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.segments) - 1)
        return i, s - self.starts[i]

    def frame(self, s):
        """(points, inward unit normals, counter-clockwise unit tangents) at arclengths s."""
        s = np.atleast_1d(s)
        i, u = self._locate(s)
        X = np.empty((s.size, 2))
        T = np.empty((s.size, 2))
        for k, seg in enumerate(self.segments):
            m = i == k
            if not m.any():
                continue
            if seg[0] == "line":
                d = (seg[2] - seg[1]) / self.lengths[k]
                X[m] = seg[1] + u[m, None] * d
                T[m] = d
            else:
                c, r, th0 = seg[1], seg[2], seg[3]
                th = th0 + u[m] / r
                X[m] = c + r * np.column_stack([np.cos(th), np.sin(th)])
                T[m] = np.column_stack([-np.sin(th), np.cos(th)])
        N = np.column_stack([-T[:, 1], T[:, 0]])  # inward for a counter-clockwise boundary
        return X, N, T

    def project(self, points):
        """Arclength of the boundary point closest to each point."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        best = np.full(len(p), np.inf)
        s = np.zeros(len(p))
        for k, seg in enumerate(self.segments):
            if seg[0] == "line":
                d = seg[2] - seg[1]
                L = self.lengths[k]
                u = np.clip(((p - seg[1]) @ d) / L, 0.0, L)
                q = seg[1] + (u / L)[:, None] * d
            else:
                c, r, th0, dth = seg[1:]
                rel = np.mod(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]) - th0, 2 * math.pi)
                # outside the arc's span: the nearer end
                past = rel > dth
                rel = np.where(past & (rel - dth > 2 * math.pi - rel), 0.0, np.minimum(rel, dth))
                u = r * rel
                q = c + r * np.column_stack([np.cos(th0 + rel), np.sin(th0 + rel)])
            dist = np.hypot(*(p - q).T)
            better = dist < best
            best[better], s[better] = dist[better], self.starts[k] + u[better]
        return s

    def depth(self, points):
        """Signed distance to the boundary, positive inside, m."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if self.kind == "disk":
            return self.sphero_radius - np.hypot(p[:, 0], p[:, 1])
        v, a, n = self.core, self.sphero_radius, self.normals
        h = ((p[:, None, :] - v[None]) * n[None]).sum(-1)  # > 0 outside edge line e
        if self.kind == "polygon":
            return -h.max(axis=1)
        inside = h.max(axis=1) <= 0
        e = np.roll(v, -1, axis=0) - v
        L2 = (e * e).sum(1)
        t = np.clip(((p[:, None, :] - v[None]) * e[None]).sum(-1) / L2, 0.0, 1.0)
        d = np.hypot(*(p[:, None, :] - v[None] - t[..., None] * e[None]).transpose(2, 0, 1))
        return np.where(inside, a + d.min(axis=1), a - d.min(axis=1))

    def breaks(self):
        """Arclengths of the segment ends (corners of the dilated polygon, arc ends)."""
        return self.starts.copy()


@dataclass
class Patch:
    """A contact load spread over ``|s - s0| <= half_width`` (see the module docstring)."""

    s0: float
    force: np.ndarray
    half_width: float
    mu: float | None = None
    profile: str = "hertz"  # or "uniform": F / (2 b) over the patch (a BEM element's load)

    def components(self, outline):
        X, N, T = outline.frame(self.s0)
        f = np.asarray(self.force, dtype=float)
        Fn, Ft = float(f @ N[0]), float(f @ T[0])
        if not Fn > 0 and self.profile == "hertz":
            raise ValueError(f"patch at s0={self.s0:.6g}: the normal force {Fn:.6g} N/m is "
                             "not compressive (a contact can only push)")
        if self.mu is not None and abs(Ft) > self.mu * Fn * (1 + 1e-9):
            raise ValueError(f"patch at s0={self.s0:.6g}: |F_t| = {abs(Ft):.6g} exceeds "
                             f"mu F_n = {self.mu * Fn:.6g}")
        return X[0], N[0], T[0], Fn, Ft

    def stick_half_width(self, outline):
        """Half-width ``c`` of the Mindlin stick zone (0 without ``mu`` or in full slip)."""
        if self.mu is None:
            return 0.0
        _, _, _, Fn, Ft = self.components(outline)
        r = 1.0 - abs(Ft) / (self.mu * Fn)
        return self.half_width * math.sqrt(max(r, 0.0))

    def profiles(self, u, outline):
        """(p(u), q(u)) in Pa for offsets ``u`` from ``s0`` along the boundary."""
        _, _, _, Fn, Ft = self.components(outline)
        b = self.half_width
        if self.profile == "uniform":
            inside = (np.abs(u) <= b).astype(float)
            return Fn / (2 * b) * inside, Ft / (2 * b) * inside
        p0 = 2.0 * Fn / (math.pi * b)
        p = p0 * np.sqrt(np.clip(1.0 - (u / b) ** 2, 0.0, None))
        if self.mu is None:
            return p, (Ft / Fn) * p
        c = self.stick_half_width(outline)
        q = self.mu * p
        if c > 0:
            q = q - self.mu * p0 * (c / b) * np.sqrt(np.clip(1.0 - (u / c) ** 2, 0.0, None))
        return p, math.copysign(1.0, Ft) * q

    def nodes(self, outline):
        """Arclengths that must be mesh nodes: the centre, the patch ends, the stick ends."""
        b, c = self.half_width, self.stick_half_width(outline)
        out = [self.s0 - b, self.s0, self.s0 + b]
        if c > 0:
            out += [self.s0 - c, self.s0 + c]
        return out


def _size(points, patches, X0, h, h_patch, grading):
    """Target element size at points: ``min(h, h_patch_i + grading * dist_i)``."""
    p = np.atleast_2d(points)
    out = np.full(len(p), float(h))
    for pt, x0, hp in zip(patches, X0, h_patch):
        d = np.maximum(np.hypot(*(p - x0).T) - pt.half_width, 0.0)
        out = np.minimum(out, hp + grading * d)
    return out


def _boundary_nodes(outline, patches, X0, h, h_patch, grading, arc_angle):
    fixed = list(outline.breaks())
    for pt in patches:
        fixed += pt.nodes(outline)
    L = outline.length
    fixed = np.unique(np.round(np.mod(fixed, L), 15))
    fixed = fixed[np.concatenate([[True], np.diff(fixed) > 1e-12 * L])]
    ends = np.append(fixed, fixed[0] + L)
    out = []
    for lo, hi in zip(ends[:-1], ends[1:]):
        s = np.linspace(lo, hi, 401)
        X, _, _ = outline.frame(s)
        hs = _size(X, patches, X0, h, h_patch, grading)
        i, _ = outline._locate(0.5 * (lo + hi))
        seg = outline.segments[int(i)]
        if seg[0] == "arc":
            hs = np.minimum(hs, seg[2] * arc_angle)
        w = np.concatenate([[0.0], np.cumsum(0.5 * (1 / hs[1:] + 1 / hs[:-1]) * np.diff(s))])
        n = max(1, int(math.ceil(w[-1] - 1e-9)))
        out.append(np.interp(np.arange(n) * w[-1] / n, w, s))
    return np.mod(np.concatenate(out), L)


def contact_mesh(outline, patches, h, h_patch=None, grading=0.25, arc_angle=math.pi / 24,
                 max_refine=12):
    """Quadratic curved ``MeshTri2`` (and its straight twin) graded around the patches.

    ``h``: element size far from the loads, m; ``h_patch``: per patch (default ``b / 4``);
    ``grading``: growth of the size with the distance from a patch; ``arc_angle``: largest
    angle a boundary element may span on an arc.
    """
    import triangle
    from skfem import MeshTri1, MeshTri2

    X0 = [outline.frame(pt.s0)[0][0] for pt in patches]
    hp = [pt.half_width / 4.0 for pt in patches] if h_patch is None else list(h_patch)
    sb = _boundary_nodes(outline, patches, X0, h, hp, grading, arc_angle)
    verts, _, _ = outline.frame(sb)
    nb = len(verts)
    segs = np.column_stack([np.arange(nb), (np.arange(nb) + 1) % nb])
    area = math.sqrt(3.0) / 4.0 * h * h
    # fixed-point area switch, no Steiner points on the boundary (fem.py's pitfalls)
    tri = triangle.triangulate({"vertices": verts, "segments": segs}, f"pq30Ya{area:.15f}")
    for _ in range(max_refine):
        P, T = tri["vertices"], tri["triangles"]
        c = P[T].mean(axis=1)
        e = P[T] - np.roll(P[T], 1, axis=1)
        A = 0.5 * np.abs(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
        target = math.sqrt(3.0) / 4.0 * _size(c, patches, X0, h, hp, grading) ** 2
        if np.all(A <= 1.5 * target):
            break
        tri = triangle.triangulate(dict(tri, triangle_max_area=target), "rpq30Ya")
    m1 = MeshTri1(np.ascontiguousarray(np.asarray(tri["vertices"], float).T),
                  np.ascontiguousarray(np.asarray(tri["triangles"], np.int64).T))
    M = MeshTri2.from_mesh(m1)
    D = M.dofs.get_facet_dofs(M.boundary_facets()).flatten()
    doflocs = M.doflocs.copy()
    # boundary edge midpoints onto the true boundary (the vertices are on it already)
    doflocs[:, D] = outline.frame(outline.project(doflocs[:, D].T))[0].T
    M = replace(M, doflocs=doflocs)
    return M, MeshTri1(np.ascontiguousarray(M.p), M.t)


@dataclass
class ContactFEM(ElasticFEM):
    """One contact load case on its own graded mesh: P4 (default) plane strain.

    Attributes after construction: ``ndof``, ``n_elements``, ``imbalance`` (net force and
    moment of the load vector about the origin, and their relative size), ``timings``.
    """

    outline: Outline
    patches: list
    h: float = 2e-3
    grading: float = 0.25
    arc_angle: float = math.pi / 24
    order: int = 4
    shear_modulus: float = 2e9
    poisson: float = 0.2
    intorder: int = 16
    solver: str = "splu"
    amg_threshold: int = 400_000
    cg_rtol: float = 1e-12
    timings: dict = field(default_factory=dict)

    def __post_init__(self):
        from skfem import ElementTriP2, ElementTriP3, ElementTriP4

        elements = {2: ElementTriP2, 3: ElementTriP3, 4: ElementTriP4}
        if self.order not in elements:
            raise ValueError(f"order must be 2, 3 or 4, got {self.order!r}")
        t0 = time.perf_counter()
        self.mesh, self.mesh1 = contact_mesh(self.outline, self.patches, self.h,
                                             grading=self.grading, arc_angle=self.arc_angle)
        t1 = time.perf_counter()
        P = self.mesh.p[:, :int(self.mesh.t.max()) + 1]  # the vertices (p also holds midpoints)
        area_c = P.mean(axis=1)
        ic = int(np.argmin(((P - area_c[:, None]) ** 2).sum(0)))
        it = int(np.argmax(P[1]))
        self._assemble(elements[self.order](), ic, it)
        t2 = time.perf_counter()
        self.f = self.load_vector()
        self.imbalance = self._imbalance(self.f)
        self.timings = {"mesh": t1 - t0, "setup": t2 - t1, "load": time.perf_counter() - t2}
        self.n_elements = self.mesh.t.shape[1]
        self.u = None

    def _patch_facets(self, pt):
        m = self.mesh
        facets = m.boundary_facets()
        mid = m.p[:, m.facets[:, facets]].mean(axis=1).T
        L = self.outline.length
        u = np.mod(self.outline.project(mid) - pt.s0 + 0.5 * L, L) - 0.5 * L
        return facets[np.abs(u) < pt.half_width]

    def _facet_points(self, facets, n):
        """Gauss points on boundary facets, mapped from the reference triangle's edges.

        Returns (element of each facet, reference points (2, nf, n), physical points
        (2, nf, n), weights ds (nf, n)). scikit-fem's ``FacetBasis`` finds the reference
        points by inverting the curved map, which misses its 1e-12 tolerance on the
        micrometre facets of a point-like patch; here they are known exactly.
        """
        m, mapping = self.mesh, self.basis.mapping
        t = m.f2t[0, facets]
        T = m.t[:, t]
        ref = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        A = ref[:, np.argmax(T == m.facets[0, facets], axis=0)]
        B = ref[:, np.argmax(T == m.facets[1, facets], axis=0)]
        g, w = np.polynomial.legendre.leggauss(n)
        g, w = 0.5 * (g + 1.0), 0.5 * w
        X = A[:, :, None] + (B - A)[:, :, None] * g[None, None, :]
        x = mapping.F(X, tind=t)
        J = mapping.DF(X, tind=t)  # (2, 2, nf, n)
        d = B - A
        tx = J[:, 0] * d[0][None, :, None] + J[:, 1] * d[1][None, :, None]
        return t, X, x, np.hypot(tx[0], tx[1]) * w[None, :]

    def load_vector(self):
        """Nodal forces of the patches (N/m), each patch's resultant rescaled to be exact."""
        f = np.zeros(self.basis.N)
        L = self.outline.length
        for pt in self.patches:
            _, n0, t0, Fn, Ft = pt.components(self.outline)
            t, X, x, ds = self._facet_points(self._patch_facets(pt), self.intorder)
            shp = x.shape[1:]
            u = np.mod(self.outline.project(x.reshape(2, -1).T) - pt.s0 + 0.5 * L, L) - 0.5 * L
            p, q = (v.reshape(shp) for v in pt.profiles(u, self.outline))
            # the Gauss rule is not exact for the sqrt ends of the profiles: rescale
            sp = Fn / float(np.sum(p * ds)) if abs(Fn) > 1e-14 * abs(Ft) else 0.0
            sq = Ft / float(np.sum(q * ds)) if abs(Ft) > 1e-14 * abs(Fn) else 0.0
            tx = (sp * p * n0[0] + sq * q * t0[0]) * ds
            ty = (sp * p * n0[1] + sq * q * t0[1]) * ds
            for k in range(self.basis.Nbfun):
                phi = np.asarray(self.basis.elem.gbasis(self.basis.mapping, X, k, tind=t)[0])
                np.add.at(f, self.basis.element_dofs[k, t],
                          (tx * phi[0] + ty * phi[1]).sum(axis=1))
        return f

    def _imbalance(self, f):
        B = self._rigid_modes()
        net = B.T @ f  # (F_x, F_y, moment about the origin)
        mag = sum(float(np.hypot(*pt.force)) for pt in self.patches)
        radius = float(np.max(np.hypot(*self.mesh.p)))
        return {"force": net[:2], "moment": float(net[2]),
                "relative_force": float(np.hypot(*net[:2]) / mag),
                "relative_moment": float(abs(net[2]) / (mag * radius))}

    def run(self, points, located=None):
        """Stress (m, 3) at points (Pa, tension positive); solves once per instance."""
        t0 = time.perf_counter()
        if self.u is None:
            self.u = self.solve(self.f)
        t1 = time.perf_counter()
        s = self.stress(self.u, points, located=located)
        self.timings.update(solve=t1 - t0, stress=time.perf_counter() - t1)
        return s


def flamant(points, origin, force):
    """Half-plane point force ``force`` at ``origin`` (Flamant-Cerruti), stress (m, 3).

    ``sigma_ij = -(2/pi) (F . x) x_i x_j / r^4``, ``x = p - origin``.
    """
    x = np.atleast_2d(points) - np.asarray(origin)
    r2 = (x * x).sum(1)
    c = -(2.0 / math.pi) * (x @ np.asarray(force)) / (r2 * r2)
    return np.column_stack([c * x[:, 0] ** 2, c * x[:, 1] ** 2, c * x[:, 0] * x[:, 1]])


def patch_effect(points, outline, patches, n=48):
    """How far point-like patches are from point forces, to leading order: stress (m, 3).

    For each patch (``mu=None``: the traction ``F w(u)``, ``w`` the normalised Hertz
    profile) the half-plane field of the patch on the tangent line at ``s0`` minus that of
    the point force ``F`` at ``s0``: ``O((b / r)^2)`` of the local stress at distance ``r``.
    Patch integral by Gauss-Chebyshev (second kind): ``int w(u) f(u) du = (2/pi)
    int_{-1}^{1} sqrt(1 - x^2) f(b x) dx``.
    """
    p = np.atleast_2d(points)
    out = np.zeros((len(p), 3))
    k = np.arange(1, n + 1)
    th = k * math.pi / (n + 1)
    wk = (2.0 / math.pi) * (math.pi / (n + 1)) * np.sin(th) ** 2
    for pt in patches:
        if pt.mu is not None:
            raise ValueError("patch_effect is for point-like patches (mu=None)")
        X0, _, t0, _, _ = pt.components(outline)
        for x, w in zip(np.cos(th), wk):
            out += w * flamant(p, X0 + pt.half_width * x * t0, pt.force)
        out -= flamant(p, X0, pt.force)
    return out
