"""Stress of contact-loaded particles with the ``point`` and ``hertz`` load models.

``sigma = sum_c sigma_c + K t_R`` (:mod:`pybsem.bem.loads`): the particular half-plane
fields of the contacts plus the BEM solution of the remainder traction ``t_R``, ``K`` the
solver's traction-to-stress operator at the points.

- ``point``: ``t_R`` comes from the per-shape table of point-force remainders
  (:func:`pybsem.bem.loads.remainder_table`), so ``K t_R`` is a few columns of the cached
  product ``K @ table`` per contact (8: four table positions, two force components).
  Per particle the cost is O(points x contacts): those columns and the Flamant fields.
- ``hertz``: ``t_R`` is integrated per contact (the patch size depends on the force), for
  all strips of all particles in one compiled loop (:mod:`pybsem.bem.patches`), and
  multiplies the whole of ``K``: per particle O(elements x patch nodes) for ``t_R`` and
  O(points x elements) for the product. Strips of contacts on arcs (a disk, a vertex
  arc) lie on the true arc (:mod:`pybsem.bem.arcs`, item 4), one compiled call per strip.

All forces here are per unit thickness (N/m).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import arc_strips, arcs, coupling, halfplane, imbalance, loads, regularise
from .patches import hertz_strip_arrays, strip_element_forces_many
from .table_product import table_product
from .boundary import _as_points

__all__ = ["ContactModelMethods", "ContactLoads", "effective_modulus", "point_table_loads", "point_stress",
           "hertz_patches", "hertz_tractions", "hertz_stress", "hertz_half_widths", "pull_inside"]


def effective_modulus(shear_modulus, poisson, plane="strain"):
    """``E*`` of two like bodies: ``1/E* = 2 (1 - nu^2) / E`` (plane strain; plane
    stress: ``E* = E / 2``), ``E = 2 G (1 + nu)``."""
    E = 2.0 * shear_modulus * (1.0 + poisson)
    return E / (2.0 * (1.0 - poisson ** 2)) if plane == "strain" else 0.5 * E


class ContactLoads:
    """Contacts of k particles placed on a boundary (forces per unit thickness).

    Attributes
    ----------
    forces, at : (q, 2) ndarray
        Forces (N/m) and given contact points (m).
    particle : (q,) ndarray of int
    n_particles : int
    origins, elements, xi, moved : from :func:`pybsem.bem.loads.place_contacts`
    """

    def __init__(self, boundary, forces, at, particle, n_particles, backend="numba"):
        self.forces = np.ascontiguousarray(forces, float)
        self.at = np.ascontiguousarray(at, float)
        self.particle = np.asarray(particle, np.int64)
        self.n_particles = int(n_particles)
        self.origins, self.elements, self.xi, self.moved = loads.place_contacts(
            boundary, self.forces, self.at, backend=backend)
        #: unit tangent and outward normal of the surface at each origin (the element's;
        #: the arc's after :func:`pybsem.bem.arcs.place_on_arcs`)
        self.tangents = boundary.tangents[self.elements]
        self.normals = boundary.normals[self.elements]

    def data_imbalance(self):
        """Per particle: (net force (k, 2), net moment (k,) about the origin at the given
        contact points, sum of |F| (k,)), N/m."""
        k, pid, f, q = self.n_particles, self.particle, self.forces, self.at
        cf, cm = imbalance.net_load(f, q, pid, k)
        mag = np.zeros(k)
        np.add.at(mag, pid, np.hypot(f[:, 0], f[:, 1]))
        return cf, cm, mag


def linear_modes(reg, B1, X, bal, boundary):
    """The linear traction modes ``2 xi - 1`` of every element, balanced together with the
    mean tractions (:mod:`pybsem.bem.loads`: the remainder has a mean and a linear part
    per element).

    A load ``[t_mean, t_lin]`` has the net force and moment ``E0 t_mean + E1 t_lin``
    (``E1``: no force; moment ``(tau x t_lin) L^2 / 6`` per element); the balancing
    correction stays the uniform plus rotational mean traction ``D`` of
    :func:`pybsem.bem.regularise.balancing_factors`, with amplitudes ``W0 t_mean + W1
    t_lin``, ``W1 = (E0 D)^-1 E1``. Returns ``E1`` (3, 2N), ``W1`` (3, 2N) and ``XP1 = X1
    - X D W1`` (2n, 2N), ``X1`` the displacement of the linear modes (``B1``)."""
    b = boundary
    N = b.n_elements
    E1 = np.zeros((3, 2 * N))
    m = b.lengths ** 2 / 6.0
    E1[2, 0::2] = -b.tangents[:, 1] * m
    E1[2, 1::2] = b.tangents[:, 0] * m
    D = bal[0]
    E0 = regularise.imbalance_operator(b.midpoints, b.lengths)
    W1 = np.linalg.solve(E0 @ D, E1)
    XP1 = reg.solve(B1)
    XP1 -= (X @ D) @ W1
    return E1, W1, XP1


def point_table_loads(cl, n_elements):
    """Sparse (k, 8N) load on the columns of the remainder table
    (:data:`pybsem.bem.loads.TABLE_COLUMNS` per element)."""
    nc = loads.TABLE_COLUMNS
    cols, vals = loads.table_columns(cl.elements, cl.xi, cl.forces)
    return sp.csr_matrix((vals.reshape(-1), (np.repeat(cl.particle, nc), cols.reshape(-1))),
                         shape=(cl.n_particles, nc * n_elements))


def point_stress(cl, points, R, n_elements, backend="numba"):
    """``point`` model: stresses (k, 3m) of the particles, and their table loads.

    ``R`` (3m, 8N) is ``K @ remainder_table`` at the points (NaN rows outside)."""
    Ts = point_table_loads(cl, n_elements)
    sigma = table_product(Ts, R.T, backend)
    sigma += halfplane.flamant_stress_groups(points, cl.origins, cl.forces, cl.particle,
                                             cl.n_particles, backend).reshape(
                                                 cl.n_particles, -1)
    return sigma, Ts


def hertz_patches(cl, boundary, R_star, E_star, mu):
    """Strips of every contact as arrays ``(contact, w, p0, q0)``, one row per strip
    (:func:`pybsem.bem.patches.hertz_strip_arrays`), in the surface's frame at the
    contact (``cl.tangents``, ``cl.normals``); contacts without a compressive normal
    force stay point forces (the returned mask)."""
    P = -(cl.forces * cl.normals).sum(1)
    Q = (cl.forces * cl.tangents).sum(1)
    c, w, p0, q0, point = hertz_strip_arrays(P, Q, R_star, E_star, mu)
    return (c, w, p0, q0), point


def hertz_tractions(cl, boundary, R_star, mu, E_star, backend="numba", patches=None,
                    solver=None):
    """``hertz`` model: remainder tractions (k, 4N), Pa (means and linear parts,
    :func:`pybsem.bem.loads.element_tractions`): the strips on straight elements of every
    particle in one call (:func:`pybsem.bem.patches.strip_element_forces_many`), those
    on arc elements on the true arcs (:func:`pybsem.bem.arc_strips.strip_arc_forces`,
    with the chords' normal correction of ``solver``, needed then)."""
    b = boundary
    (c, w, p0, q0), point = patches if patches is not None else \
        hertz_patches(cl, b, R_star, E_star, mu)
    on_arc = arcs.element_arcs(b).group[cl.elements] >= 0
    flat = ~on_arc[c]
    ef, em = strip_element_forces_many(b, cl.origins[c[flat]], cl.elements[c[flat]],
                                       w[flat], p0[flat], q0[flat], cl.particle[c[flat]],
                                       cl.n_particles, backend)
    pf = point & ~on_arc
    if np.any(pf):
        o = cl.origins[pf]
        f1, m1 = loads.point_element_forces(b, o, cl.forces[pf], backend=backend,
                                            moments=True)
        m1 *= loads.linear_weights(b, o)[:, :, None]
        np.add.at(ef, cl.particle[pf], f1)
        np.add.at(em, cl.particle[pf], m1)
    T = loads.element_tractions(b, ef, em)
    if np.any(on_arc):
        if solver is None:
            raise ValueError("hertz contacts on arcs need the solver (its correction of "
                             "the chords' normal)")
        k, N = cl.n_particles, b.n_elements
        af, am = np.zeros((k, N, 2)), np.zeros((k, N, 2))
        for i in np.nonzero(~flat)[0]:
            j = c[i]
            f1, m1 = arc_strips.strip_arc_forces(b, cl.origins[j], int(cl.elements[j]),
                                                 cl.tangents[j], cl.normals[j],
                                                 float(w[i]), float(p0[i]), float(q0[i]))
            af[cl.particle[j]] += f1
            am[cl.particle[j]] += m1
        pa = point & on_arc
        if np.any(pa):
            f1, m1 = arc_strips.point_arc_forces(b, cl.origins[pa], cl.forces[pa],
                                                 cl.elements[pa])
            np.add.at(af, cl.particle[pa], f1)
            np.add.at(am, cl.particle[pa], m1)
        cf, cm = imbalance.net_load(cl.forces[on_arc], cl.origins[on_arc],
                                    cl.particle[on_arc], k)
        net = np.vstack([cf.T, cm])
        T = T + arc_strips.strip_arc_tractions(solver, af, am, net,
                                               solver._correction_operators())
    return T


def hertz_stress(cl, boundary, points, K, K1, R_star, mu, E_star, backend="numba",
                 solver=None, given=None):
    """``hertz`` model: stresses (k, 3m) and the remainder tractions (k, 4N); ``K``, ``K1``
    the stress operators of the mean and linear traction modes at ``points``. The
    particular fields of contacts on arcs are evaluated at the ``given`` points (the true
    surface, as the ``point`` model does; default ``points``), the others at
    ``points``."""
    b = boundary
    k, N2 = cl.n_particles, 2 * b.n_elements
    strips, point = hertz_patches(cl, b, R_star, E_star, mu)
    T = hertz_tractions(cl, b, R_star, mu, E_star, backend, (strips, point), solver)
    sigma = T[:, :N2] @ K.T + T[:, N2:] @ K1.T
    on_arc = arcs.element_arcs(b).group[cl.elements] >= 0
    c, w, p0, q0 = strips
    for where, x in ((~on_arc, points), (on_arc, points if given is None else given)):
        pc = point & where
        if np.any(pc):
            sigma += halfplane.flamant_stress_groups(x, cl.origins[pc], cl.forces[pc],
                                                     cl.particle[pc], k,
                                                     backend).reshape(k, -1)
        i = where[c]
        if np.any(i):
            ci = c[i]
            sigma += halfplane.strip_stress_groups(x, cl.origins[ci], cl.tangents[ci],
                                                   -cl.normals[ci], w[i], p0[i], q0[i],
                                                   cl.particle[ci], k,
                                                   backend).reshape(k, -1)
    return sigma, T


def hertz_half_widths(cl, boundary, R_star, E_star):
    """Hertz half-width of every contact (0 where it stays a point force), m."""
    P = -(cl.forces * cl.normals).sum(1)
    return np.where(P > 0, halfplane.hertz_half_width(P, np.asarray(R_star, float),
                                                      E_star), 0.0)


def pull_inside(boundary, points, reach, depth):
    """Points outside the polygonal boundary by at most ``reach`` (the sliver between a
    vertex arc and its chords, or the boundary itself) moved to ``depth`` inside their
    closest boundary point; returns (points, mask of the moved ones)."""
    from .assembly import closest_boundary_point
    b = boundary
    p = np.array(points, float)
    d = b.signed_distance(p)
    mv = (d > -depth) & (d <= reach)
    if np.any(mv):
        e, xi = closest_boundary_point(b, p[mv])
        foot = b.starts[e] + (xi * b.lengths[e])[:, None] * b.tangents[e]
        p[mv] = foot - depth * b.normals[e]
    return p, mv


class ContactModelMethods:
    """The ``point`` and ``hertz`` load models' part of :class:`pybsem.StressSolver`
    (uses its boundary, operators and settings)."""

    def evaluation_points(self, points):
        """Where the stress of the points is evaluated (m, 2): the points themselves,
        except (``point``, ``hertz``) those on the BEM boundary or outside it within the
        true particle (between a vertex arc and its chords), evaluated ``1e-6`` element
        lengths inside their closest boundary point: the stress on the boundary."""
        p = _as_points(points)
        if self.load_model == "paper":
            return p
        q, _ = pull_inside(self.boundary, p, np.inf, 1e-6 * self.element_length)
        return q

    def _cached_evaluation_points(self, p, key):
        """:meth:`evaluation_points` of a point set, kept with its operators."""
        x = self._eval_pts.get(key)
        if x is None:
            x = self.evaluation_points(p)
            self._eval_pts[key] = x
            while len(self._eval_pts) > max(self.cache_size, 1):
                self._eval_pts.popitem(last=False)
        return x

    def _require_paper(self, what):
        if self.load_model != "paper":
            raise ValueError(f"{what} with contact forces is the paper's coupling: it needs "
                             f"load_model='paper' (this solver has {self.load_model!r}); "
                             "per-element tractions (traction=) work with every model")

    def _contact_arrays(self, traction, forces, at):
        if traction is not None:
            raise ValueError("give exactly one of traction= or forces= (with at=)")
        if at is None:
            raise ValueError("forces= needs at= (contact points)")
        f, q = _as_points(forces, "forces"), _as_points(at, "at")
        if f.shape != q.shape:
            raise ValueError(f"forces {f.shape} and contact points {q.shape} differ in "
                             "shape")
        return f, q

    def _contact_set(self, f, q, pid, k, roles, vertices, edges):
        if roles is not None:
            coupling.parse_roles(roles, f.shape[0], vertices, edges)      # validation
        cl = ContactLoads(self.boundary, f / self.thickness, q, pid, k, self.backend)
        if self.load_model in ("point", "hertz"):   # on the true arcs, not their chords
            arcs.place_on_arcs(self.boundary, cl)
        return cl

    def _hertz_args(self, R_star, mu):
        Rs = self.R_star if R_star is None else np.asarray(R_star, float)
        if np.any(~(np.asarray(Rs) > 0)):
            raise ValueError(f"R_star must be > 0, got {R_star!r}")
        mu_ = self.mu if mu is None else float(mu)
        if not mu_ >= 0:
            raise ValueError(f"mu must be >= 0, got {mu!r}")
        return Rs, mu_

    def _contact_stress(self, p, key, f, q, pid, k, roles, vertices, edges, R_star, mu):
        """``point``/``hertz``: stresses (k, 3m) of contact sets and their imbalances
        (``force``, ``moment``: the net of the remainder load the BEM solves, i.e. of the
        data up to the remainder's discretisation; ``contact_*``: of the data)."""
        cl = self._contact_set(f, q, pid, k, roles, vertices, edges)
        x = self._cached_evaluation_points(p, key)
        if self.load_model == "point":      # the Flamant fields at the given points
            sigma, Ts = point_stress(cl, p, self._remainder_operator(p, key),
                                     self.n_elements, self.backend)
            v = np.asarray(Ts @ self._table_E.T)
        else:
            Rs, mu_ = self._hertz_args(R_star, mu)
            sigma, T = hertz_stress(cl, self.boundary, x, self._operator(p, key),
                                    self._operator_linear(p, key), Rs, mu_, self.E_star,
                                    self.backend, self, p)
            v = T @ self._E_linear().T
        return sigma, self._contact_imbalances(cl, v)

    def _contact_imbalances(self, cl, v):
        th = self.thickness
        cf, cm, mag = cl.data_imbalance()
        return [imbalance.make_imbalance(th * v[i], th * float(mag[i]), self.boundary.size,
                                         th * cf[i], th * float(cm[i]))
                for i in range(cl.n_particles)]

    #: the stress operators of the chords' normal correction (hertz contacts on arcs)
    _arc_ops = None

    def _correction_operators(self):
        """:func:`pybsem.bem.arcs.correction_operators`, computed once."""
        if self._arc_ops is None:
            self._arc_ops = arcs.correction_operators(self)
        return self._arc_ops

    def _E_linear(self):
        """Net force and moment (3, 4N) of a load ``[t_mean, t_lin]``."""
        return np.hstack([self._E, self._E1])

    def _operator_linear(self, p, key):
        """The stress operator of the linear traction modes (3m, 2N), cached with the
        operator of the mean tractions."""
        K1 = self._ops1.get(key)
        if K1 is None or key not in self._ops:
            self._ops.pop(key, None)
            self._operator(p, key)
            K1 = self._ops1[key]
        self._ops1.move_to_end(key)
        return K1

    def _remainder_table(self):
        if self._table is None:
            self._table = arcs.remainder_table(self)        # loads' on straight edges
            self._table_E = self._E_linear() @ self._table
        return self._table

    def _remainder_operator(self, p, key):
        """``K @ remainder_table`` at the points (3m, 8N), cached like the operator."""
        R = self._rem_ops.get(key)
        if R is not None:
            self._rem_ops.move_to_end(key)
            return R
        self._check_operator_memory(p.shape[0], 3 + 3 * loads.TABLE_XI.size, "point-load")
        N2 = 2 * self.n_elements
        T = self._remainder_table()
        K = self._operator(p, key)
        R = np.asfortranarray(K @ T[:N2] + self._operator_linear(p, key) @ T[N2:])
        self._rem_ops[key] = R
        while len(self._rem_ops) > self.cache_size:
            self._rem_ops.popitem(last=False)
        return R

    def _model_imbalance(self, forces, at, roles, vertices, edges, R_star, mu):
        """:class:`LoadImbalance` of one contact set (``point``, ``hertz``)."""
        f, q = self._contact_arrays(None, forces, at)
        cl = self._contact_set(f, q, np.zeros(f.shape[0], np.int64), 1, roles,
                               vertices, edges)
        if self.load_model == "point":
            self._remainder_table()
            v = np.asarray(point_table_loads(cl, self.n_elements)
                           @ self._table_E.T)
        else:
            Rs, mu_ = self._hertz_args(R_star, mu)
            v = hertz_tractions(cl, self.boundary, Rs, mu_, self.E_star,
                                self.backend, solver=self) @ self._E_linear().T
        return self._contact_imbalances(cl, v)[0]
