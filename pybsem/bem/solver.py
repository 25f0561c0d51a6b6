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

import numpy as np

from . import assembly, contact_models, coupling, loads, regularise
from .boundary import Disk, Spheropolygon, _as_points
from .displacement import DisplacementMethods
from . import imbalance
from .imbalance import LoadImbalance
from .memory import MemoryChecks, available_memory, dense_memory
from .points import AccuracyWarning, OutsideWarning, PointChecks

__all__ = ["StressSolver", "LoadImbalance", "AccuracyWarning", "OutsideWarning",
           "available_memory", "dense_memory"]

#: fewer elements than this with ``scheme="constant"`` warn (patch test: 10-34 % error at
#: 3-5 elements, 2.2 % at 8; ``docs/stability.md``)
MIN_CONSTANT_ELEMENTS = 8


class StressSolver(contact_models.ContactModelMethods, PointChecks, MemoryChecks,
                   DisplacementMethods):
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
    load_model : {"point", "hertz", "paper"}, optional
        How contact forces enter (``docs/bem.md``, section 10). ``"point"``: each
        force at its contact point with its exact resultant and moment (singularity
        subtraction with the Flamant-Cerruti half-plane field), on the boundary of the
        true spheropolygon (vertex arcs included). ``"hertz"``: the same with each force
        spread as a Hertz pressure and a Cattaneo-Mindlin shear. ``"paper"``: the
        paper's rule (uniform traction on the element of the contact, active contacts
        decomposed on the two edges' normals) on the dilated polygon.
        Default: ``"point"``.
    mu : float, optional
        Friction coefficient of the ``hertz`` model's Mindlin shear (the paper: 0.5).
    R_star : float or None, optional
        Effective contact radius of the ``hertz`` model, m. None: the sphero-radius (a
        rounded vertex on a flat edge, either role) for a spheropolygon, the radius for
        a disk (a disk on a flat wall or edge).
    arc_element_length : float, optional
        Target length of the elements on the vertex arcs for the ``point`` and ``hertz``
        models (default: an eighth of ``element_length``; the edge elements next to an
        arc are graded from it).
    max_memory : float or None, optional
        Bytes the dense arrays may take (the set-up, :func:`dense_memory`, and each point
        operator, ``48 m N`` bytes for ``m`` points). None (default): the memory this
        process can still allocate (:func:`available_memory`); ``float("inf")``: no check.
        Above it the constructor (or the operator build) raises a ``ValueError`` naming
        the element count, the estimate and the limit, instead of letting the operating
        system kill the process part-way through the allocation.

    Attributes
    ----------
    boundary : pybsem.bem.boundary.Boundary
    element_midpoints, element_normals : (N, 2) ndarray
    element_lengths : (N,) ndarray
    element_edges : (N,) ndarray of int
        Dilated edge of each element (-1 for a disk).
    displacement_nodes : (n, 2) ndarray
        Nodes of the boundary displacement (collocation points).
    """

    def __init__(self, shape, shear_modulus=2e9, poisson=0.2, element_length=None,
                 plane="strain", scheme="quadratic", regularisation="bordered",
                 thickness=1.0, backend="numba", warn_imbalance=0.1, cache_size=8,
                 max_memory=None, load_model="point", mu=0.5, R_star=None,
                 arc_element_length=None):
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
        if load_model not in loads.LOAD_MODELS:
            raise ValueError(f"load_model must be one of {loads.LOAD_MODELS}, got "
                             f"{load_model!r}")
        if not float(mu) >= 0:
            raise ValueError(f"mu must be >= 0, got {mu!r}")
        self.load_model = load_model
        self.mu = float(mu)
        if R_star is None:
            R_star = shape.radius if isinstance(shape, Disk) else shape.sphero_radius
        if not float(R_star) > 0:
            raise ValueError(f"R_star must be > 0, got {R_star!r}")
        self.R_star = float(R_star)
        self.E_star = contact_models.effective_modulus(G, nu, plane)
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
        if max_memory is not None and not float(max_memory) > 0:
            raise ValueError(f"max_memory must be > 0 (bytes) or None, got {max_memory!r}")
        self.max_memory = None if max_memory is None else float(max_memory)
        self.arc_element_length = arc_element_length
        self.boundary = self._make_boundary(element_length)
        b = self.boundary
        self.element_length = float(b.lengths.max())
        self._check_setup_memory()
        if scheme == "constant" and b.n_elements < MIN_CONSTANT_ELEMENTS:
            warnings.warn(
                f"scheme='constant' with {b.n_elements} elements: the constant scheme is "
                f"inaccurate below {MIN_CONSTANT_ELEMENTS} elements (patch test: 19.5 %, "
                "34 %, 9.8 % error on disks of 3, 4, 5 elements, 10.5 % on a triangle of "
                "3); use a smaller element_length= or scheme='quadratic' (exact there)",
                AccuracyWarning, stacklevel=2)

        # point/hertz: the remainder traction also has a linear part on every element
        self._linear = load_model != "paper"
        system = assembly.assemble(b, self.nu_kernel, G, scheme, backend, self._linear)
        self.displacement_nodes = system.points
        # the factorisation is needed only here: a local, freed with the set-up's arrays
        reg = regularise.RegularisedSolver(system.A, system.B, system.points, b.midpoints,
                                           regularisation)
        B1 = system.B1
        del system          # A is in the factorisation now: free it before X is formed
        X = reg.traction_to_displacement()                # (2n, 2N), t in Pa -> u in m
        self._bal = regularise.balancing_factors(b.midpoints, b.lengths)
        if self._linear:
            self._E1, self._W1, self._XP1 = contact_models.linear_modes(
                reg, B1, X, self._bal, b)
        del B1, reg
        self._XP = regularise.apply_balancing(X, self._bal, inplace=True)
        self._E = regularise.imbalance_operator(b.midpoints, b.lengths)
        self._ops = OrderedDict()
        self._ops1 = OrderedDict()
        self._disp_ops = OrderedDict()
        self._pinfo = OrderedDict()
        self._rem_ops = OrderedDict()
        self._eval_pts = OrderedDict()
        self._table = None

    # -- memory -----------------------------------------------------------------------
    def _memory_limit(self):
        """(limit in bytes or None, description) for the dense arrays."""
        if self.max_memory is not None:
            if math.isinf(self.max_memory):
                return None, "no limit"
            return self.max_memory, "max_memory="
        avail, src = available_memory()
        return avail, src

    def _make_boundary(self, element_length):
        """The BEM boundary of this solver's shape and load model at ``element_length``:
        the dilated polygon for ``"paper"``, the true spheropolygon otherwise."""
        if self.load_model == "paper" or isinstance(self.shape, Disk):
            return self.shape.boundary(element_length)
        return loads.rounded_boundary(self.shape, element_length, self.arc_element_length)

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

    # -- loads ------------------------------------------------------------------------
    def contact_loads(self, forces, at, roles, vertices=None, edges=None):
        """Contact forces to element forces (:func:`pybsem.bem.coupling.assign_contacts`):
        the paper's coupling, ``load_model="paper"`` only."""
        self._require_paper("contact_loads()/contact_tractions()")
        return coupling.assign_contacts(self.boundary, forces, at, roles, vertices, edges)

    def contact_tractions(self, forces, at, roles, vertices=None, edges=None):
        """Per-element traction (N, 2), Pa, from contact forces ON the particle.

        See :func:`pybsem.bem.coupling.contact_tractions`; uses this solver's thickness.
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
                  edges=None, R_star=None, mu=None):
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
            return imbalance.traction_imbalance(self._E, self._traction_vector(traction),
                                                self.boundary, self.thickness)
        if self.load_model != "paper":
            return self._model_imbalance(forces, at, roles, vertices, edges, R_star, mu)
        loads = self.contact_loads(forces, at, roles, vertices, edges)
        return imbalance.contact_imbalance(self.boundary, loads, _as_points(forces),
                                           _as_points(at))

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
        return self._operator(p, self._key(p), chunk)

    def _operator(self, p, key, chunk=256):
        K = self._ops.get(key)
        if K is not None:
            self._ops.move_to_end(key)
            return K
        N = self.n_elements
        lin = self._linear
        self._check_operator_memory(p.shape[0], 6 if lin else 3, "stress")
        # column-major: a particle reads only the columns of its loaded elements
        K = np.full((3 * p.shape[0], 2 * N), np.nan, order="F")
        K1 = np.full((3 * p.shape[0], 2 * N), np.nan, order="F") if lin else None
        ok = np.nonzero(self._point_info(p, key).inside)[0]
        q = self.evaluation_points(p)
        for s in range(0, ok.size, chunk):
            idx = ok[s:s + chunk]
            rows = (3 * idx[:, None] + np.arange(3)[None, :]).reshape(-1)
            K[rows], K1_rows = self._stress_operators(q[idx])
            if lin:
                K1[rows] = K1_rows
        self._ops[key] = K
        while len(self._ops) > self.cache_size:
            self._ops.popitem(last=False)
        if lin:
            self._ops1[key] = K1
            while len(self._ops1) > self.cache_size:
                self._ops1.popitem(last=False)
        return K

    def _stress_operators(self, q):
        """Stress operators (3m, 2N) at evaluation points ``q`` inside the BEM boundary,
        not cached: of the mean tractions (balanced) and, with the linear traction modes
        (``point``, ``hertz``), of those (balanced with the means; else None)."""
        Dm, Sm, *Dm1 = assembly.interior_operators(self.boundary, q, self.nu_kernel,
                                                   self.shear_modulus, self.scheme,
                                                   self.backend, self._linear)
        K = regularise.apply_balancing(Dm, self._bal) - Sm @ self._XP
        if not self._linear:
            return K, None
        return K, Dm1[0] - (Dm @ self._bal[0]) @ self._W1 - Sm @ self._XP1

    def clear_cache(self):
        """Forget the cached stress and displacement operators."""
        self._ops.clear()
        self._ops1.clear()
        self._disp_ops.clear()
        self._pinfo.clear()
        self._rem_ops.clear()
        self._eval_pts.clear()

    # -- results ----------------------------------------------------------------------
    def _load(self, traction, forces, at, roles, vertices, edges):
        """Sparse load: (columns, values) of the traction vector, and the imbalance."""
        if (traction is None) == (forces is None):
            raise ValueError("give exactly one of traction= or forces= (with at= and "
                             "roles=)")
        if traction is not None:
            t = self._traction_vector(traction)
            cols = np.nonzero(t)[0]
            return cols, t[cols], imbalance.traction_imbalance(self._E, t, self.boundary,
                                                                self.thickness)
        if at is None or roles is None:
            raise ValueError("forces= needs at= (contact points) and roles=")
        f, p = _as_points(forces, "forces"), _as_points(at, "at")
        loads = self.contact_loads(f, p, roles, vertices, edges)
        el = loads.elements
        vals = loads.forces / (self.boundary.lengths[el, None] * self.thickness)
        cols = np.column_stack([2 * el, 2 * el + 1]).reshape(-1)
        return cols, vals.reshape(-1), imbalance.contact_imbalance(self.boundary, loads, f, p)

    def stress(self, points, traction=None, *, forces=None, at=None, roles=None,
               vertices=None, edges=None, return_info=False, outside="nan", R_star=None,
               mu=None):
        """Stress at interior points of a traction-loaded particle.

        Give either a per-element ``traction`` or a contact set (``forces``, ``at``,
        ``roles`` and optionally ``vertices``/``edges``). The solver's ``load_model``
        says how the contacts enter: ``"paper"`` maps them to element tractions
        (:func:`pybsem.bem.coupling.assign_contacts`); ``"point"`` and ``"hertz"`` put
        each force at its contact point, or spread it as a Hertz/Mindlin patch, with its
        exact resultant and moment (:mod:`pybsem.bem.contact_models`; ``roles`` are then
        only checked).

        The load is made self-equilibrated first (the L2-smallest uniform + rotational
        correction, :func:`pybsem.bem.regularise.balancing_projection`): the stress is
        that of the balanced part. The removed imbalance is returned with
        ``return_info=True`` and a warning is issued above ``warn_imbalance``.

        Parameters
        ----------
        points : (m, 2) array_like
            Evaluation points, local frame, m. Points outside the BEM boundary (or on
            it) give NaN (see ``outside``). Repeat the same points to reuse the cached
            operator. With ``scheme="constant"``, points inside the boundary but outside
            :meth:`trusted`, or closer than one element length to the boundary, give an
            :class:`AccuracyWarning` (one per call, with the count).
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
        outside : {"nan", "raise"}, optional
            Points outside the BEM boundary or on it: NaN rows with an
            :class:`OutsideWarning` naming the count and the first such point
            (default), or a ``ValueError`` naming them.
        R_star, mu : optional
            ``load_model="hertz"``: effective radius (m; scalar or one per contact) and
            friction coefficient of this call (default: the solver's).

        Returns
        -------
        sigma : (m, 3) ndarray
            ``sigma_xx, sigma_yy, sigma_xy`` in Pa, local frame, tension positive.
        info : LoadImbalance
            Only with ``return_info=True``.
        """
        p = _as_points(points)
        key = self._key(p)
        self._check_points(p, key, outside)
        if forces is not None and self.load_model != "paper":
            f, q = self._contact_arrays(traction, forces, at)
            sigma, imbs = self._contact_stress(p, key, f, q, np.zeros(f.shape[0], np.int64),
                                               1, roles, vertices, edges, R_star, mu)
            self._check_imbalance(imbs[0])
            sigma = sigma.reshape(-1, 3)
            return (sigma, imbs[0]) if return_info else sigma
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        K = self._operator(p, key)
        if cols.size:
            sigma = (K[:, cols] @ vals).reshape(-1, 3)
        else:
            sigma = np.where(np.isnan(K[:, 0]), np.nan, 0.0).reshape(-1, 3)
        return (sigma, imb) if return_info else sigma

    def stress_many(self, points, tractions=None, *, forces=None, at=None, roles=None,
                    vertices=None, edges=None, particle=None, n_particles=None,
                    return_info=False, outside="nan", R_star=None, mu=None):
        """Stress of many particles of this shape at the same points, in one product.

        Either stacked per-element ``tractions`` (k, N, 2), or the contacts of all
        particles concatenated (``forces``, ``at``, ``roles``, ``vertices``, ``edges`` as
        in :meth:`stress`, one row per contact) with ``particle`` (q,) the particle each
        contact belongs to (0 .. k-1; a dump's rows as they are). The contacts are
        assigned to elements in one vectorised call and the stresses of all particles
        come from one product with the cached operator: the result equals a loop of
        :meth:`stress` calls (to rounding) without its per-call Python cost.

        Parameters
        ----------
        points : (m, 2) array_like
            Evaluation points, local frame, m (the same for every particle).
        tractions : (k, N, 2) array_like, optional
            Per-element tractions of the k particles, Pa.
        forces, at, roles, vertices, edges : optional
            All particles' contacts, concatenated (local frames, forces ON the particle).
        particle : (q,) array_like of int, optional
            Particle index of each contact (needed with ``forces``).
        n_particles : int, optional
            k (default ``particle.max() + 1``; particles without contacts get zero
            stress).
        return_info : bool, optional
            Also return the list of k :class:`LoadImbalance`.
        outside : {"nan", "raise"}, optional
            As in :meth:`stress`.
        R_star, mu : optional
            As in :meth:`stress` (``R_star`` one per contact row, or a scalar).

        Returns
        -------
        sigma : (k, m, 3) ndarray
            Pa, local frames, tension positive.
        info : list of LoadImbalance
            Only with ``return_info=True``.
        """
        p = _as_points(points)
        key = self._key(p)
        self._check_points(p, key, outside)
        N, m = self.n_elements, p.shape[0]
        if (tractions is None) == (forces is None):
            raise ValueError("give exactly one of tractions= or forces= (with at=, "
                             "roles= and particle=)")
        if tractions is not None:
            T = np.asarray(tractions, float)
            if T.ndim != 3 or T.shape[1:] != (N, 2):
                raise ValueError(f"tractions must have shape (k, {N}, 2), got {T.shape}")
            if not np.all(np.isfinite(T)):
                raise ValueError("tractions contain non-finite values")
            k = T.shape[0]
            self._check_batch_memory(k, m)
            T2 = T.reshape(k, 2 * N)
            imbs = imbalance.stacked_imbalances(self._E, T, self.boundary, self.thickness)
            K = self._operator(p, key)
            if np.count_nonzero(T2) < 0.25 * T2.size:     # contact loads: a few elements
                import scipy.sparse as sp
                sigma = np.asarray(sp.csr_matrix(T2) @ K.T)             # (k, 3m)
                if self._point_info(p, key).n_outside:
                    sigma[:, ~np.repeat(self._point_info(p, key).inside, 3)] = np.nan
            else:
                sigma = T2 @ K.T                                      # (k, 3m)
        else:
            if at is None or particle is None or (roles is None
                                                  and self.load_model == "paper"):
                raise ValueError("forces= needs at=, roles= and particle=")
            f, q = _as_points(forces, "forces"), _as_points(at, "at")
            pid = np.asarray(particle).reshape(-1)
            if pid.size != f.shape[0]:
                raise ValueError(f"{pid.size} particle indices for {f.shape[0]} contacts")
            if pid.size and (not np.issubdtype(pid.dtype, np.integer) or pid.min() < 0):
                raise ValueError("particle must hold integers >= 0")
            pid = pid.astype(np.int64)
            k = int(n_particles) if n_particles is not None else \
                (int(pid.max()) + 1 if pid.size else 0)
            if pid.size and pid.max() >= k:
                raise ValueError(f"particle index {int(pid.max())} >= n_particles={k}")
            self._check_batch_memory(k, m)
            if self.load_model != "paper":
                sigma, imbs = self._contact_stress(p, key, f, q, pid, k, roles, vertices,
                                                   edges, R_star, mu)
            else:
                sigma, imbs = self._paper_stress_many(p, key, f, q, pid, k, roles,
                                                      vertices, edges)
        worst = [i for i, imb in enumerate(imbs)
                 if self.warn_imbalance is not None and imb.relative > self.warn_imbalance]
        if worst:
            j = max(worst, key=lambda i: imbs[i].relative)
            warnings.warn(
                f"load imbalance above {self.warn_imbalance:g} in {len(worst)} of {k} "
                f"particles (the largest: particle {j}, {imbs[j].relative:.2%}); the "
                "stress is that of the balanced part", RuntimeWarning, stacklevel=2)
        sigma = sigma.reshape(k, m, 3)
        return (sigma, imbs) if return_info else sigma

    def _paper_stress_many(self, p, key, f, q, pid, k, roles, vertices, edges):
        """The paper's coupling for concatenated contacts: (k, 3m) and the imbalances."""
        loads_ = self.contact_loads(f, q, roles, vertices, edges)
        el, fe = loads_.elements, loads_.forces
        pe = pid[loads_.contact]
        imbs = imbalance.contact_imbalances(self.boundary, k, pe, el, fe, pid, f, q)
        vals = fe / (self.boundary.lengths[el, None] * self.thickness)
        import scipy.sparse as sp
        Ts = sp.csr_matrix((vals.reshape(-1), (np.repeat(pe, 2),
                            np.column_stack([2 * el, 2 * el + 1]).reshape(-1))),
                           shape=(k, 2 * self.n_elements))
        sigma = np.asarray(Ts @ self._operator(p, key).T)            # (k, 3m)
        if self._point_info(p, key).n_outside:                        # unloaded: NaN too
            sigma[:, ~np.repeat(self._point_info(p, key).inside, 3)] = np.nan
        return sigma, imbs
