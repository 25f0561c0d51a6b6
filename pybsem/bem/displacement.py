"""Displacements of a loaded particle: at the displacement nodes and at interior points
(Somigliana identity), up to a rigid-body motion. A part of :class:`StressSolver`, which
provides the load (``_load``), the balanced traction-to-displacement operator (``_XP``) and
the point bookkeeping."""

from __future__ import annotations

import numpy as np

from . import assembly, regularise
from .boundary import _as_points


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
                     vertices=None, edges=None, outside="nan"):
        """Displacement at interior points (Somigliana identity), m.

        Same load arguments and rigid-body convention as :meth:`boundary_displacement`;
        ``outside`` as in :meth:`stress`.

        Returns
        -------
        (m, 2) ndarray
            NaN outside the BEM boundary.
        """
        p = _as_points(points)
        key = self._key(p)
        self._check_points(p, key, outside, accuracy=False)
        if forces is not None:
            self._require_paper("displacement()")
        cols, vals, imb = self._load(traction, forces, at, roles, vertices, edges)
        self._check_imbalance(imb)
        K = self._disp_ops.get(key)
        if K is None:
            self._check_operator_memory(p.shape[0], 2, "displacement")
            K = np.full((2 * p.shape[0], 2 * self.n_elements), np.nan, order="F")
            ok = np.nonzero(self._point_info(p, key).inside)[0]
            if ok.size:
                Gi, Hi = assembly.displacement_operators(self.boundary,
                                                         self.evaluation_points(p)[ok],
                                                         self.nu_kernel, self.shear_modulus,
                                                         self.scheme, self.backend)
                rows = (2 * ok[:, None] + np.arange(2)[None, :]).reshape(-1)
                K[rows] = regularise.apply_balancing(Gi, self._bal) - Hi @ self._XP
            self._disp_ops[key] = K
            while len(self._disp_ops) > self.cache_size:
                self._disp_ops.popitem(last=False)
        return (K[:, cols] @ vals).reshape(-1, 2)
