"""Displacements of a loaded particle: at the displacement nodes and at interior points
(Somigliana identity), up to a rigid-body motion. A part of :class:`StressSolver`, which
provides the load (``_load``), the balanced traction-to-displacement operator (``_XP``) and
the point bookkeeping.

Contact forces with the ``point`` and ``hertz`` models: as for the stress
(:mod:`pybsem.bem.loads`), ``u = sum_c u_c + u_R``: the half-plane displacements of the
contacts (:mod:`pybsem.bem.halfplane_displacement`, Flamant's point force or the strip
integrated over its patch, ``ln(r / size)``, ``size`` the boundary's radius) plus the BEM
displacement of the remainder traction (its element means and linear parts,
``u_R = Kd t_mean + Kd1 t_lin``, ``Kd = G_i P - H_i XP``, ``Kd1 = G_i1 - G_i D W1 - H_i
XP1``, balanced as the stress operators). The rigid-body motion is that of these
definitions (the remainder's nodal displacements orthogonal to the rigid modes, the
half-plane fields without one of their own): it differs from the ``paper`` model's.
"""

from __future__ import annotations

import numpy as np

from . import assembly, halfplane_displacement as hpu, regularise
from .boundary import _as_points
from .contact_models import hertz_patches, hertz_tractions, point_table_loads


class DisplacementMethods:
    """``boundary_displacement()`` and ``displacement()`` of :class:`StressSolver`."""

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
        if forces is not None:
            self._require_paper("boundary_displacement()")
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        return (self._XP[:, cols] @ vals).reshape(-1, 2)

    def displacement(self, points, traction=None, *, forces=None, at=None, roles=None,
                     vertices=None, edges=None, outside="nan", R_star=None, mu=None):
        """Displacement at interior points (Somigliana identity), m.

        Same load arguments as :meth:`stress`; the rigid-body convention of
        :meth:`boundary_displacement` (``point``, ``hertz`` with contact forces: the module
        docstring's); ``outside`` as in :meth:`stress`.

        Returns
        -------
        (m, 2) ndarray
            NaN outside the BEM boundary.
        """
        p = _as_points(points)
        key = self._key(p)
        self._check_points(p, key, outside, accuracy=False)
        if forces is not None and self.load_model != "paper":
            return self._contact_displacement(p, key, forces, at, roles, vertices, edges,
                                              R_star, mu)
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        K = self._displacement_operators(p, key)[0]
        return (K[:, cols] @ vals).reshape(-1, 2)

    def _displacement_operators(self, p, key):
        """``(Kd, Kd1)`` (2m, 2N) at the points (NaN rows outside), cached: the balanced
        mean tractions' and (``point``, ``hertz``; else None) the linear modes'."""
        ops = self._disp_ops.get(key)
        if ops is not None:
            return ops
        m, N2 = p.shape[0], 2 * self.n_elements
        self._check_operator_memory(m, 4 if self._linear else 2, "displacement")
        K = np.full((2 * m, N2), np.nan, order="F")
        K1 = np.full((2 * m, N2), np.nan, order="F") if self._linear else None
        ok = np.nonzero(self._point_info(p, key).inside)[0]
        if ok.size:
            Gi, Hi, *Gi1 = assembly.displacement_operators(
                self.boundary, self.evaluation_points(p)[ok], self.nu_kernel,
                self.shear_modulus, self.scheme, self.backend, linear=self._linear)
            rows = (2 * ok[:, None] + np.arange(2)[None, :]).reshape(-1)
            K[rows] = regularise.apply_balancing(Gi, self._bal) - Hi @ self._XP
            if self._linear:
                K1[rows] = Gi1[0] - (Gi @ self._bal[0]) @ self._W1 - Hi @ self._XP1
        self._disp_ops[key] = (K, K1)
        while len(self._disp_ops) > self.cache_size:
            self._disp_ops.popitem(last=False)
        return K, K1

    def _contact_displacement(self, p, key, forces, at, roles, vertices, edges, R_star,
                              mu):
        """``point``/``hertz``: displacement (m, 2) of one contact set (module docstring)."""
        f, q = self._contact_arrays(None, forces, at)
        cl = self._contact_set(f, q, np.zeros(f.shape[0], np.int64), 1, roles, vertices,
                               edges)
        b, N2 = self.boundary, 2 * self.n_elements
        x = self._cached_evaluation_points(p, key)
        args = (self.shear_modulus, 3.0 - 4.0 * self.nu_kernel, b.size, self.backend)
        if self.load_model == "point":
            T = np.asarray(point_table_loads(cl, self.n_elements)
                           @ self._remainder_table().T)
            point = np.ones(f.shape[0], bool)
            u = 0.0
        else:
            Rs, mu_ = self._hertz_args(R_star, mu)
            (c, w, p0, q0), point = hertz_patches(cl, b, Rs, self.E_star, mu_)
            T = hertz_tractions(cl, b, Rs, mu_, self.E_star, self.backend,
                                ((c, w, p0, q0), point), self)
            u = hpu.strip_displacement(x, cl.origins[c], cl.tangents[c], -cl.normals[c], w,
                                       p0, q0, *args) if c.size else 0.0
        self._check_imbalance(self._contact_imbalances(cl, T @ self._E_linear().T)[0])
        # the half-plane of a point force: its element's (point), the surface's (hertz)
        inw = -(b.normals[cl.elements] if self.load_model == "point" else cl.normals)
        u = u + hpu.flamant_displacement(x, cl.origins[point], cl.forces[point],
                                         inw[point], *args)
        K, K1 = self._displacement_operators(p, key)
        return (K @ T[0, :N2] + K1 @ T[0, N2:]).reshape(-1, 2) + u
