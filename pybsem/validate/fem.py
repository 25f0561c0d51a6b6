"""Finite element reference for the Brazilian disk: scikit-fem, quadratic (P2) triangles.

:class:`ElasticFEM` is the plane-strain machinery (assembly, rigid-mode removal,
factorisation, point location, stress at points) it shares with the contact-load
reference of :mod:`pybsem.validate.fem_contacts` (P4 on the same kind of curved mesh).

Independent of the BEM code. Needs the optional ``fem`` extra (``scikit-fem``, ``triangle``;
``pyamg`` for meshes beyond ~50k DOF). Plane strain, isoparametric P2 triangles on a
curved-edge mesh of the disk (boundary edge midpoints on the circle), mesh nodes at the four
ends of the loaded arcs, at the top of the disk and at the centre.

Pitfalls handled here:

- ``triangle``'s area switch is written in fixed-point notation (``a0.000100`` not
  ``a1e-04``, which triangle reads as area 1 plus the ``e`` switch);
- the ``Y`` switch keeps Steiner points off the boundary, whose points are all on the circle;
- ``MeshTri2`` has no element finder: points are located on the straight-sided twin mesh,
  then mapped back through the curved (isoparametric) mapping;
- SuperLU is slow beyond ~50k DOF: ``solver="auto"`` switches to
  pyamg-preconditioned CG beyond 100k DOF, where it was faster here (at 74k DOF SuperLU
  with the MMD_AT_PLUS_A ordering was still the faster of the two).

Rigid modes are removed by fixing (u_x, u_y) at the centre node and u_x at the top node;
for a balanced load their reactions vanish (reported as ``reaction``).

Timing is split as for the BEM: ``t_mesh`` (triangle, not counted by either method),
``t_points`` (locating the evaluation points, once per point set), ``t_setup`` (basis, stiffness assembly, condensation, factorisation or AMG hierarchy, once
per shape) and ``t_load`` (load vector, solve, stress at the requested points, per load case).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

__all__ = ["BrazilianFEM", "ElasticFEM", "disk_mesh", "fem_available"]


def fem_available() -> tuple[bool, str]:
    """(True, "") when scikit-fem and triangle import, else (False, why)."""
    try:
        import skfem  # noqa: F401
        import triangle  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return False, f"{exc} (install the 'fem' extra: scikit-fem, triangle)"
    return True, ""


def _boundary_angles(h: float, R: float, alpha: float) -> np.ndarray:
    """Boundary node angles: arc ends at pi/2 +- alpha and 3pi/2 +- alpha, nodes at pi/2, 3pi/2.

    Each of the 4 loaded half-arcs and 2 free arcs is cut into pieces of length <= h.
    """
    pieces = []
    # loaded half-arcs [pi/2 - alpha, pi/2], [pi/2, pi/2 + alpha], free arc to 3pi/2 - alpha, ...
    breaks = [
        math.pi / 2 - alpha,
        math.pi / 2,
        math.pi / 2 + alpha,
        3 * math.pi / 2 - alpha,
        3 * math.pi / 2,
        3 * math.pi / 2 + alpha,
        2 * math.pi + math.pi / 2 - alpha,
    ]
    for lo, hi in zip(breaks[:-1], breaks[1:]):
        n = max(1, int(math.ceil((hi - lo) * R / h)))
        pieces.append(np.linspace(lo, hi, n + 1)[:-1])
    return np.concatenate(pieces)


def disk_mesh(h: float, R: float = 0.1, alpha: float = math.radians(7.5)):
    """Quadratic curved-edge triangle mesh of the disk with target edge length ``h``.

    Returns the scikit-fem ``MeshTri2`` and its straight-sided ``MeshTri1`` twin (same
    vertices and triangles), both with the triangle order used by the solver.
    """
    import triangle
    from skfem import MeshTri1, MeshTri2

    th = _boundary_angles(h, R, alpha)
    nb = th.size
    verts = np.column_stack([R * np.cos(th), R * np.sin(th)])
    verts = np.vstack([verts, [[0.0, 0.0]]])  # the centre node
    segs = np.column_stack([np.arange(nb), (np.arange(nb) + 1) % nb])
    area = math.sqrt(3.0) / 4.0 * h * h
    # fixed-point area (see the module docstring), quality 30 deg, no boundary Steiner points
    opts = f"pq30Ya{area:.12f}"
    out = triangle.triangulate({"vertices": verts, "segments": segs}, opts)
    p = np.asarray(out["vertices"], dtype=float).T
    t = np.asarray(out["triangles"], dtype=np.int64).T
    m1 = MeshTri1(p, t)
    M = MeshTri2.from_mesh(m1)
    D = M.dofs.get_facet_dofs(M.boundary_facets()).flatten()
    doflocs = M.doflocs.copy()
    # boundary vertices are on the circle already; move the boundary edge midpoints onto it
    doflocs[:, D] *= R / np.linalg.norm(doflocs[:, D], axis=0)
    from dataclasses import replace

    M = replace(M, doflocs=doflocs)
    m1 = MeshTri1(M.p, M.t)
    return M, m1


class ElasticFEM:
    """Plane-strain linear elasticity on a curved ``MeshTri2``: the shared machinery.

    A subclass sets ``mesh`` (``MeshTri2``), ``mesh1`` (its straight-sided twin),
    ``shear_modulus``, ``poisson``, ``solver``, ``amg_threshold`` and ``cg_rtol``, then
    calls :meth:`_assemble` with the element and the two nodes that remove the rigid
    modes: (u_x, u_y) fixed at ``node_xy`` and u_x at ``node_x`` (for a balanced load
    their reactions vanish; :meth:`solve` reports them as ``reaction``).
    """

    def _assemble(self, element, node_xy: int, node_x: int):
        from skfem import Basis, ElementVector, asm
        from skfem.models.elasticity import linear_elasticity

        G, nu = self.shear_modulus, self.poisson
        lam = 2.0 * G * nu / (1.0 - 2.0 * nu)  # plane strain Lame constants
        self.lam, self.mu = lam, G
        self.basis = Basis(self.mesh, ElementVector(element))
        K = asm(linear_elasticity(lam, G), self.basis).tocsr()
        self.ndof = self.basis.N
        nd = self.basis.nodal_dofs
        self.fixed = np.array([nd[0, node_xy], nd[1, node_xy], nd[0, node_x]])
        self.free = np.setdiff1d(np.arange(self.ndof), self.fixed)
        self.K = K
        Kff = K[self.free][:, self.free].tocsc()
        self.method = self.solver
        if self.method == "auto":
            self.method = "amg" if self.ndof > self.amg_threshold else "splu"
            if self.method == "amg":
                try:
                    import pyamg  # noqa: F401
                except ImportError:  # pragma: no cover - optional
                    self.method = "splu"  # slow beyond ~100k DOF, but correct
        if self.method == "splu":
            self._lu = spla.splu(Kff, permc_spec="MMD_AT_PLUS_A")
        elif self.method == "amg":
            import pyamg

            self._Kff = Kff.tocsr()
            self._ml = pyamg.smoothed_aggregation_solver(
                self._Kff, B=self._rigid_modes()[self.free], symmetry="symmetric"
            )
            self._M = self._ml.aspreconditioner(cycle="V")
        else:
            raise ValueError(f"unknown solver {self.solver!r}")

    def _rigid_modes(self) -> np.ndarray:
        """Rigid-body modes on the dof locations (for the AMG near-null space)."""
        X = self.basis.doflocs
        B = np.zeros((self.ndof, 3))
        B[0::2, 0] = 1.0
        B[1::2, 1] = 1.0
        B[0::2, 2] = -X[1, 0::2]
        B[1::2, 2] = X[0, 1::2]
        return B

    def solve(self, f: np.ndarray) -> np.ndarray:
        u = np.zeros(self.ndof)
        ff = f[self.free]
        if self.method == "splu":
            u[self.free] = self._lu.solve(ff)
        else:
            x, info = spla.cg(self._Kff, ff, M=self._M, rtol=self.cg_rtol, maxiter=2000)
            if info != 0:
                raise RuntimeError(f"CG did not converge (info={info})")
            u[self.free] = x
        self.reaction = float(np.abs(self.K[self.fixed] @ u - f[self.fixed]).max())
        return u

    def locate(self, points):
        """Element(s) containing each point and the local coordinates there.

        Returns ``(point_index, cell, X)`` over all (point, containing element) pairs: a
        point at a mesh node or on an edge belongs to every element meeting there.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        m1, M = self.mesh1, self.mesh
        mapping = self.basis.mapping
        V = m1.p[:, m1.t]  # (2, 3, nt) straight-sided twin
        a, b, c = V[:, 0], V[:, 1], V[:, 2]
        det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        curved = np.zeros(m1.t.shape[1], dtype=bool)
        curved[M.f2t[0, M.boundary_facets()]] = True
        tol = 1e-9
        idx, cells, locs = [], [], []
        for i, (x, y) in enumerate(pts):
            l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det
            l2 = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det
            # straight elements: the P2 map is affine, barycentrics are exact
            found = 0
            for j in np.nonzero(~curved & (l1 >= -tol) & (l2 >= -tol) & (1 - l1 - l2 >= -tol))[0]:
                idx.append(i)
                cells.append(j)
                locs.append((l1[j], l2[j]))
                found += 1
            # curved elements near the point: invert the isoparametric map (Newton)
            for j in np.nonzero(curved & (l1 > -0.1) & (l2 > -0.1) & (1 - l1 - l2 > -0.1))[0]:
                try:
                    Xj = mapping.invF(np.array([[[x]], [[y]]]), tind=np.array([j]))[:, 0, 0]
                except Exception:  # Newton failed: the point is far from this element
                    continue
                if Xj[0] >= -tol and Xj[1] >= -tol and 1 - Xj[0] - Xj[1] >= -tol:
                    idx.append(i)
                    cells.append(j)
                    locs.append(tuple(Xj))
                    found += 1
            if not found:
                raise ValueError(f"point {(x, y)} is outside the mesh")
        return np.asarray(idx), np.asarray(cells), np.asarray(locs).T[:, :, None]

    def stress(self, u: np.ndarray, points=None, located=None) -> np.ndarray:
        """Stress (m, 3) at ``points``: the average over all elements containing the point.

        A point at a mesh node (the centre) gets the average of the P2 stresses of the
        elements meeting there; a point inside an element its value.
        ``located`` (from :meth:`locate`) skips the point location.
        """
        idx, cells, X = self.locate(points) if located is None else located
        mapping = self.basis.mapping
        grad = np.zeros((2, 2, cells.size))
        for k in range(self.basis.Nbfun):
            phi = self.basis.elem.gbasis(mapping, X, k, tind=cells)[0]
            grad += phi.grad[:, :, :, 0] * u[self.basis.element_dofs[k, cells]]
        exx, eyy = grad[0, 0], grad[1, 1]
        exy = 0.5 * (grad[0, 1] + grad[1, 0])
        tr = exx + eyy
        G, lam = self.mu, self.lam
        per = np.column_stack([2 * G * exx + lam * tr, 2 * G * eyy + lam * tr, 2 * G * exy])
        m = int(idx.max()) + 1
        cnt = np.bincount(idx, minlength=m).astype(float)
        out = np.zeros((m, 3))
        for c in range(3):
            out[:, c] = np.bincount(idx, weights=per[:, c], minlength=m) / cnt
        return out


@dataclass
class BrazilianFEM(ElasticFEM):
    """One mesh of the Brazilian disk: assemble and factorise once, solve per load case."""

    h: float
    R: float = 0.1
    alpha: float = math.radians(7.5)
    shear_modulus: float = 2e9
    poisson: float = 0.2
    solver: str = "auto"  # "splu", "amg" or "auto" (amg beyond amg_threshold DOF)
    amg_threshold: int = 100_000
    cg_rtol: float = 1e-10
    timings: dict = field(default_factory=dict)

    def __post_init__(self):
        from skfem import ElementTriP2

        t0 = time.perf_counter()
        self.mesh, self.mesh1 = disk_mesh(self.h, self.R, self.alpha)
        t1 = time.perf_counter()
        c1 = time.process_time()
        # rigid modes: (ux, uy) at the centre node, ux at the top node
        P = self.mesh.p
        ic = int(np.argmin(P[0] ** 2 + P[1] ** 2))
        it = int(np.argmin(P[0] ** 2 + (P[1] - self.R) ** 2))
        self._assemble(ElementTriP2(), ic, it)
        t2 = time.perf_counter()
        self.timings = {"mesh": t1 - t0, "setup": t2 - t1, "setup_cpu": time.process_time() - c1}
        self.n_elements = self.mesh.t.shape[1]

    def load_vector(self, p: float) -> np.ndarray:
        """Radial pressure p (inward) on the arcs |angle - (+-pi/2)| <= alpha."""
        from skfem import FacetBasis, LinearForm
        from skfem.helpers import dot

        m = self.mesh
        facets = m.boundary_facets()
        mid = m.p[:, m.facets[:, facets]].mean(axis=1)
        ang = np.arctan2(mid[1], mid[0])
        loaded = facets[np.abs(np.abs(ang) - math.pi / 2) < self.alpha]
        fb = FacetBasis(m, self.basis.elem, facets=loaded, intorder=6)

        @LinearForm
        def pressure(v, w):
            return -p * dot(w.n, v)

        return pressure.assemble(fb)

    def run(self, p: float, points) -> tuple[np.ndarray, float, float]:
        c0 = time.process_time()
        out = self._run(p, points)
        self.timings["run_cpu"] = time.process_time() - c0
        return out

    def _run(self, p: float, points) -> tuple[np.ndarray, float, float]:
        """One load case: (stress at points, point-location time, per-load time).

        Point location is per point set (cacheable, like the BEM's stress operator); the
        per-load time is load vector + solve + stress at the located points.
        """
        t0 = time.perf_counter()
        located = self.locate(points)
        t1 = time.perf_counter()
        f = self.load_vector(p)
        u = self.solve(f)
        s = self.stress(u, located=located)
        return s, t1 - t0, time.perf_counter() - t1
