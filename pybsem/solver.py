"""Sub-particle stress of a traction-loaded particle: the :class:`StressSolver`.

One solver per particle *shape*: everything that depends only on the shape (the BEM
matrices, their factorisation, the regularised traction-to-displacement operator and,
per set of evaluation points, the traction-to-stress operator) is computed once and
reused for every particle of that shape and every snapshot. A particle then costs only
the columns of the operator belonging to its few loaded elements.

Example
-------
An octagon (an edge on top and at the bottom) squeezed by two passive contacts:

>>> import numpy as np, pybsem
>>> ang = np.arange(8) * np.pi / 4 + np.pi / 8
>>> octagon = pybsem.Spheropolygon(0.0195 * np.c_[np.cos(ang), np.sin(ang)], 1e-3)
>>> solver = pybsem.StressSolver(octagon)          # G = 2 GPa, nu = 0.2, plane strain
>>> h = 0.0195 * np.cos(np.pi / 8) + 5e-4           # apothem + a/2: inside the contact layer
>>> f = np.array([[0.0, -1e4], [0.0, 1e4]])         # forces ON the particle, N
>>> at = np.array([[0.0, h], [0.0, -h]])            # contact points, local frame, m
>>> pts = np.array([[0.0, 0.0], [0.005, 0.002]])
>>> sigma, info = solver.stress(pts, forces=f, at=at, roles="passive", return_info=True)
>>> bool(sigma[0, 1] < 0 < sigma[0, 0]), info.relative < 1e-12
(True, True)
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from . import coupling
from .bem import assembly, regularise
from .geometry import Disk, Spheropolygon, _as_points

__all__ = ["StressSolver", "LoadImbalance", "principal_stresses", "rotate_stress"]


@dataclass
class LoadImbalance:
    """Net force and moment of a load: what keeps it from being self-equilibrated.

    Attributes
    ----------
    force : (2,) ndarray
        Net force of the element tractions, N (``sum t l * thickness``).
    moment : float
        Net moment of the element tractions about the local origin, N m.
    relative_force : float
        ``|force|`` over the sum of the magnitudes of the element forces (0 if unloaded).
    relative_moment : float
        ``|moment|`` over that sum times the boundary's radius (0 if unloaded).
    contact_force, contact_moment : (2,) ndarray and float, or None
        The same for the contact forces at their contact points (when the load came from
        contacts). The two differ in the moment: an element carries its force at its
        midpoint, not at the contact point.
    """
    force: np.ndarray
    moment: float
    relative_force: float
    relative_moment: float
    contact_force: np.ndarray | None = None
    contact_moment: float | None = None

    @property
    def relative(self):
        """The larger of the two relative imbalances."""
        return max(self.relative_force, self.relative_moment)


def principal_stresses(sigma):
    """Principal stresses and direction.

    Parameters
    ----------
    sigma : (m, 3) array_like
        ``sigma_xx, sigma_yy, sigma_xy`` (Pa, tension positive).

    Returns
    -------
    (m, 3) ndarray
        ``sigma_1 >= sigma_2`` (Pa) and the angle of the ``sigma_1`` direction from the x
        axis (rad, in (-pi/2, pi/2]).
    """
    s = np.atleast_2d(np.asarray(sigma, float))
    c = 0.5 * (s[:, 0] + s[:, 1])
    r = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    th = 0.5 * np.arctan2(2 * s[:, 2], s[:, 0] - s[:, 1])
    th = np.where(th <= -0.5 * np.pi, th + np.pi, th)
    return np.column_stack([c + r, c - r, th])


def rotate_stress(sigma, theta):
    """Rotate stress tensors by ``theta`` (rad): local frame to global (``R s R^T``).

    Parameters
    ----------
    sigma : (m, 3) array_like
        ``sigma_xx, sigma_yy, sigma_xy`` in the local frame, Pa.
    theta : float
        The particle's orientation, rad.
    """
    s = np.atleast_2d(np.asarray(sigma, float))
    c, si = math.cos(theta), math.sin(theta)
    c2, s2, cs = c * c, si * si, c * si
    xx = c2 * s[:, 0] + s2 * s[:, 1] - 2 * cs * s[:, 2]
    yy = s2 * s[:, 0] + c2 * s[:, 1] + 2 * cs * s[:, 2]
    xy = cs * (s[:, 0] - s[:, 1]) + (c2 - s2) * s[:, 2]
    return np.column_stack([xx, yy, xy])


class StressSolver:
    """BEM stress solver for one particle shape under a pure traction load.

    Parameters
    ----------
    shape : Spheropolygon or Disk
        The particle shape, local frame.
    shear_modulus : float, optional
        G, Pa (the paper: 2e9). The stress does not depend on it (exactly); the
        displacements do.
    poisson : float, optional
        Poisson's ratio (the paper: 0.2). The stress depends on it only through the
        discretisation error.
    element_length : float, optional
        Target element length, m. None: the paper's rule (the sphero-radius for a
        spheropolygon, ``shape.n_elements`` elements for a disk).
    plane : {"strain", "stress"}, optional
        Plane strain (default) or plane stress (``nu -> nu / (1 + nu)``).
    scheme : {"quadratic", "linear", "constant"}, optional
        Boundary displacement representation (tractions are always constant per element):
        continuous quadratic (default), continuous linear, or the paper's constant
        elements. See ``docs/bem.md`` for their measured accuracy.
    regularisation : {"bordered", "lutz"}, optional
        Pure-traction regularisation (:mod:`pybsem.bem.regularise`).
    thickness : float, optional
        Out-of-plane thickness, m (traction = force / (element length * thickness)).
    backend : {"numba", "numpy"}, optional
        Integration back end (numpy is the slow reference twin).
    warn_imbalance : float or None, optional
        Warn when the relative load imbalance of a call exceeds this (default 0.1).
        The stress is always that of the balanced part (see :meth:`stress`).
    cache_size : int, optional
        How many evaluation-point sets keep their stress operator (LRU).

    Attributes
    ----------
    boundary : pybsem.geometry.Boundary
    element_midpoints, element_normals : (N, 2) ndarray
    element_lengths : (N,) ndarray
    element_edges : (N,) ndarray of int
        Dilated edge of each element (-1 for a disk).
    displacement_nodes : (n, 2) ndarray
        Nodes of the boundary displacement (collocation points).
    """

    def __init__(self, shape, shear_modulus=2e9, poisson=0.2, element_length=None,
                 plane="strain", scheme="quadratic", regularisation="bordered",
                 thickness=1.0, backend="numba", warn_imbalance=0.1, cache_size=8):
        if not isinstance(shape, (Spheropolygon, Disk)):
            raise TypeError("shape must be a pybsem.Spheropolygon or pybsem.Disk")
        G = float(shear_modulus)
        if not (G > 0 and math.isfinite(G)):
            raise ValueError(f"shear_modulus must be > 0, got {shear_modulus!r}")
        nu = float(poisson)
        if not -1.0 < nu < 0.5:
            raise ValueError(f"poisson must be in (-1, 0.5), got {poisson!r}")
        if scheme not in assembly.SCHEMES:
            raise ValueError(f"scheme must be one of {assembly.SCHEMES}, got {scheme!r}")
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        if not float(thickness) > 0:
            raise ValueError("thickness must be > 0")
        self.shape = shape
        self.shear_modulus = G
        self.poisson = nu
        self.plane = plane
        self.nu_kernel = assembly.effective_poisson(nu, plane)
        self.scheme = scheme
        self.regularisation = regularisation
        self.thickness = float(thickness)
        self.backend = backend
        self.warn_imbalance = warn_imbalance
        self.cache_size = int(cache_size)
        self.boundary = shape.boundary(element_length)
        b = self.boundary
        self.element_length = float(b.lengths.max())

        system = assembly.assemble(b, self.nu_kernel, G, scheme, backend)
        self.displacement_nodes = system.points
        self._reg = regularise.RegularisedSolver(system.A, system.B, system.points,
                                                 b.midpoints, regularisation)
        X = self._reg.traction_to_displacement()          # (2n, 2N), t in Pa -> u in m
        self._bal = regularise.balancing_factors(b.midpoints, b.lengths)
        self._XP = regularise.apply_balancing(X, self._bal)
        self._E = regularise.imbalance_operator(b.midpoints, b.lengths)
        self._ops = OrderedDict()
        self._disp_ops = OrderedDict()

    def __repr__(self):
        return (f"StressSolver({self.shape!r}, n_elements={self.n_elements}, "
                f"scheme={self.scheme!r}, plane={self.plane!r})")

    # -- geometry ---------------------------------------------------------------------
    @property
    def n_elements(self):
        return self.boundary.n_elements

    @property
    def element_midpoints(self):
        return self.boundary.midpoints

    @property
    def element_normals(self):
        return self.boundary.normals

    @property
    def element_lengths(self):
        return self.boundary.lengths

    @property
    def element_edges(self):
        return self.boundary.element_edge

    def inside(self, points):
        """Bool mask: strictly inside the BEM boundary (where the stress is defined).

        Points within ``1e-10`` element lengths of the boundary count as outside.
        """
        return self.boundary.contains(points, margin=1e-10 * self.element_length)

    def trusted(self, points):
        """Bool mask: where the paper trusts the stress (section 2.3.2).

        Spheropolygon: inside the core polygon (boundary included). Disk: inside the
        radius ``R - l/2`` (``l`` the element length).

        Parameters
        ----------
        points : (m, 2) array_like
            Local frame, m.
        """
        p = _as_points(points)
        if isinstance(self.shape, Disk):
            return np.hypot(p[:, 0], p[:, 1]) <= self.shape.radius - 0.5 * self.element_length
        return self.shape.in_core(p)

    # -- loads ------------------------------------------------------------------------
    def contact_loads(self, forces, at, roles, vertices=None, edges=None):
        """Contact forces to element forces (:func:`pybsem.coupling.assign_contacts`)."""
        return coupling.assign_contacts(self.boundary, forces, at, roles, vertices, edges)

    def contact_tractions(self, forces, at, roles, vertices=None, edges=None):
        """Per-element traction (N, 2), Pa, from contact forces ON the particle.

        See :func:`pybsem.coupling.contact_tractions`; uses this solver's thickness.
        """
        return self.contact_loads(forces, at, roles, vertices, edges).dense(
            self.boundary, self.thickness)

    def _traction_vector(self, traction):
        t = np.asarray(traction, float)
        if t.shape != (self.n_elements, 2):
            raise ValueError(f"traction must have shape ({self.n_elements}, 2), got "
                             f"{t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("traction contains non-finite values")
        return t.reshape(-1)

    def imbalance(self, traction=None, *, forces=None, at=None, roles=None, vertices=None,
                  edges=None):
        """Load imbalance (net force and moment) of a traction or a contact set.

        Parameters
        ----------
        traction : (N, 2) array_like, optional
            Per-element traction, Pa.
        forces, at, roles, vertices, edges : optional
            A contact set instead (as in :meth:`stress`).

        Returns
        -------
        LoadImbalance
        """
        if (traction is None) == (forces is None):
            raise ValueError("give exactly one of traction= or forces=")
        if traction is not None:
            return self._imbalance_dense(self._traction_vector(traction))
        loads = self.contact_loads(forces, at, roles, vertices, edges)
        return self._imbalance_loads(loads, _as_points(forces), _as_points(at))

    def _imbalance_dense(self, tvec):
        v = self._E @ tvec * self.thickness
        mag = float(np.sum(np.hypot(tvec[0::2], tvec[1::2]) * self.boundary.lengths)) \
            * self.thickness
        return self._make_imbalance(v, mag)

    def _make_imbalance(self, v, mag, cf=None, cm=None):
        Rb = self.boundary.size
        F = v[:2].copy()
        rf = float(np.hypot(*F) / mag) if mag > 0 else 0.0
        rm = float(abs(v[2]) / (mag * Rb)) if mag > 0 else 0.0
        return LoadImbalance(F, float(v[2]), rf, rm, cf, cm)

    def _imbalance_loads(self, loads, f, p):
        m = self.boundary.midpoints[loads.elements]
        fe = loads.forces
        v = np.array([fe[:, 0].sum(), fe[:, 1].sum(),
                      float(np.sum(m[:, 0] * fe[:, 1] - m[:, 1] * fe[:, 0]))])
        # magnitude: per element, after summing the entries of one element
        t = np.zeros((self.n_elements, 2))
        np.add.at(t, loads.elements, fe)
        mag = float(np.sum(np.hypot(t[:, 0], t[:, 1])))
        cf = f.sum(axis=0)
        cm = float(np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]))
        return self._make_imbalance(v, mag, cf, cm)

    def _check_imbalance(self, imb):
        if self.warn_imbalance is not None and imb.relative > self.warn_imbalance:
            warnings.warn(
                f"load imbalance: net force {imb.force} N ({imb.relative_force:.2%}), net "
                f"moment {imb.moment:.4g} N m ({imb.relative_moment:.2%}); the stress is "
                "that of the balanced part", RuntimeWarning, stacklevel=3)

    # -- operators --------------------------------------------------------------------
    @staticmethod
    def _key(p):
        return (p.shape[0], hashlib.blake2b(p.tobytes(), digest_size=16).hexdigest())

    def operator(self, points, chunk=256):
        """Traction-to-stress operator at the points, cached (LRU keyed by the points).

        Parameters
        ----------
        points : (m, 2) array_like
            Local frame, m.

        Returns
        -------
        (3m, 2N) ndarray
            ``sigma.reshape(-1) = K @ t.reshape(-1)`` for a per-element traction ``t``
            (Pa); rows ``3a + c`` with c = xx, yy, xy. The balancing projection is
            included (``K = K_raw P``). Rows of points outside the BEM boundary (or on
            it) are NaN.
        """
        p = _as_points(points)
        key = self._key(p)
        K = self._ops.get(key)
        if K is not None:
            self._ops.move_to_end(key)
            return K
        N = self.n_elements
        # column-major: a particle reads only the columns of its loaded elements
        K = np.full((3 * p.shape[0], 2 * N), np.nan, order="F")
        ok = np.nonzero(self.inside(p))[0]
        for s in range(0, ok.size, chunk):
            idx = ok[s:s + chunk]
            Dm, Sm = assembly.interior_operators(self.boundary, p[idx], self.nu_kernel,
                                                 self.shear_modulus, self.scheme,
                                                 self.backend)
            rows = (3 * idx[:, None] + np.arange(3)[None, :]).reshape(-1)
            K[rows] = regularise.apply_balancing(Dm, self._bal) - Sm @ self._XP
        self._ops[key] = K
        while len(self._ops) > self.cache_size:
            self._ops.popitem(last=False)
        return K

    def clear_cache(self):
        """Forget the cached stress and displacement operators."""
        self._ops.clear()
        self._disp_ops.clear()

    # -- results ----------------------------------------------------------------------
    def _load(self, traction, forces, at, roles, vertices, edges):
        """Sparse load: (columns, values) of the traction vector, and the imbalance."""
        if (traction is None) == (forces is None):
            raise ValueError("give exactly one of traction= or forces= (with at= and "
                             "roles=)")
        if traction is not None:
            t = self._traction_vector(traction)
            cols = np.nonzero(t)[0]
            return cols, t[cols], self._imbalance_dense(t)
        if at is None or roles is None:
            raise ValueError("forces= needs at= (contact points) and roles=")
        f, p = _as_points(forces, "forces"), _as_points(at, "at")
        loads = self.contact_loads(f, p, roles, vertices, edges)
        el = loads.elements
        vals = loads.forces / (self.boundary.lengths[el, None] * self.thickness)
        cols = np.column_stack([2 * el, 2 * el + 1]).reshape(-1)
        return cols, vals.reshape(-1), self._imbalance_loads(loads, f, p)

    def stress(self, points, traction=None, *, forces=None, at=None, roles=None,
               vertices=None, edges=None, return_info=False):
        """Stress at interior points of a traction-loaded particle.

        Give either a per-element ``traction`` or a contact set (``forces``, ``at``,
        ``roles`` and optionally ``vertices``/``edges``), which is mapped to element
        tractions by :func:`pybsem.coupling.assign_contacts`.

        The load is made self-equilibrated first (the L2-smallest uniform + rotational
        correction, :func:`pybsem.bem.regularise.balancing_projection`): the stress is
        that of the balanced part. The removed imbalance is returned with
        ``return_info=True`` and a warning is issued above ``warn_imbalance``.

        Parameters
        ----------
        points : (m, 2) array_like
            Evaluation points, local frame, m. Points outside the BEM boundary (or on
            it) give NaN. Repeat the same points to reuse the cached operator.
        traction : (N, 2) array_like, optional
            Per-element traction, Pa (force per unit length and thickness).
        forces : (k, 2) array_like, optional
            Contact forces acting ON this particle, local frame, N.
        at : (k, 2) array_like, optional
            Contact points, local frame, m.
        roles : str or sequence, optional
            ``"passive"``, ``("active", vertex)``, ``"disk"``, per contact or one for
            all; strings with ``vertices=`` (and ``edges=``) as in the dump columns.
        vertices, edges : (k,) array_like of int, optional
            Dump columns: vertex of "active" rows, edge of "passive" rows (-1: closest).
        return_info : bool, optional
            Also return the :class:`LoadImbalance`.

        Returns
        -------
        sigma : (m, 3) ndarray
            ``sigma_xx, sigma_yy, sigma_xy`` in Pa, local frame, tension positive.
        info : LoadImbalance
            Only with ``return_info=True``.
        """
        p = _as_points(points)
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        K = self.operator(p)
        if cols.size:
            sigma = (K[:, cols] @ vals).reshape(-1, 3)
        else:
            sigma = np.where(np.isnan(K[:, 0]), np.nan, 0.0).reshape(-1, 3)
        return (sigma, imb) if return_info else sigma

    def boundary_displacement(self, traction=None, *, forces=None, at=None, roles=None,
                              vertices=None, edges=None):
        """Displacement at the displacement nodes (:attr:`displacement_nodes`), m.

        The balanced part of the load, without rigid-body motion (the nodal
        displacements are orthogonal to the three rigid-body modes). Depends on G, nu and
        the plane assumption.

        Returns
        -------
        (n, 2) ndarray
        """
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        return (self._XP[:, cols] @ vals).reshape(-1, 2)

    def displacement(self, points, traction=None, *, forces=None, at=None, roles=None,
                     vertices=None, edges=None):
        """Displacement at interior points (Somigliana identity), m.

        Same load arguments and rigid-body convention as :meth:`boundary_displacement`.

        Returns
        -------
        (m, 2) ndarray
            NaN outside the BEM boundary.
        """
        p = _as_points(points)
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        key = self._key(p)
        K = self._disp_ops.get(key)
        if K is None:
            K = np.full((2 * p.shape[0], 2 * self.n_elements), np.nan, order="F")
            ok = np.nonzero(self.inside(p))[0]
            if ok.size:
                Gi, Hi = assembly.displacement_operators(self.boundary, p[ok],
                                                         self.nu_kernel, self.shear_modulus,
                                                         self.scheme, self.backend)
                rows = (2 * ok[:, None] + np.arange(2)[None, :]).reshape(-1)
                K[rows] = regularise.apply_balancing(Gi, self._bal) - Hi @ self._XP
            self._disp_ops[key] = K
            while len(self._disp_ops) > self.cache_size:
                self._disp_ops.popitem(last=False)
        return (K[:, cols] @ vals).reshape(-1, 2)
