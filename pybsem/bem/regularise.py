"""Pure-traction problems: rigid-body modes, load imbalance, regularised solve.

With tractions given on the whole boundary, ``A`` in ``A U = B T`` is singular: its null
space is spanned by the rigid-body modes ``eta`` (two translations and the rotation,
evaluated at the displacement nodes; paper eq. 16). Two regularisations (paper 2.1.2):

``"bordered"`` (default)
    ``[[A, eta], [eta^T, 0]] [U; lam] = [B T; 0]``: non-singular; ``U`` has no rigid-body
    part (``eta^T U = 0``) and ``lam`` absorbs whatever part of ``B T`` is not in the
    range of ``A``.
``"lutz"``
    Lutz's ``C = A + J eta^T`` with ``J = B D``, where the columns of ``D`` are the
    traction modes of a uniform traction in x, in y and a rotational traction
    ``(-y, x)`` (so ``J`` is the right-hand side of an unbalanced load and is not in the
    range of ``A``). For a consistent right-hand side ``C z = B T`` gives ``A z = B T``
    and ``eta^T z = 0``.

Both give the same stresses for a balanced load (to discretisation error; a test checks).

Load imbalance. The right-hand side is consistent only for a self-equilibrated traction.
A real contact set is balanced only to the quasi-static tolerances, so the solver first
measures the imbalance (net force and moment, :func:`net_load`) and removes it with the
L2-smallest correction (:func:`balancing_projection`): the uniform plus rotational
traction field ``t_c = c_1 + c_2 (-y, x)`` that carries exactly the net force and moment.
The stress is that of the balanced part ``P T``; the imbalance is reported, never hidden.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["rigid_modes", "traction_modes", "imbalance_operator", "net_load",
           "balancing_projection", "balancing_factors", "apply_balancing",
           "RegularisedSolver", "METHODS"]

METHODS = ("bordered", "lutz")


def _centre_scale(points):
    c = points.mean(axis=0)
    s = float(np.max(np.hypot(*(points - c).T)))
    return c, (s if s > 0 else 1.0)


def rigid_modes(points, orthonormal=True):
    """Rigid-body modes at the displacement nodes, (2n, 3).

    Columns: translation x, translation y, rotation ``(-(y - yc), x - xc)`` (about the
    nodes' mean, scaled by their radius). With ``orthonormal`` the columns are replaced
    by an orthonormal basis of the same span.
    """
    p = np.asarray(points, float)
    c, s = _centre_scale(p)
    n = p.shape[0]
    eta = np.zeros((2 * n, 3))
    eta[0::2, 0] = 1.0
    eta[1::2, 1] = 1.0
    eta[0::2, 2] = -(p[:, 1] - c[1]) / s
    eta[1::2, 2] = (p[:, 0] - c[0]) / s
    if orthonormal:
        eta = np.linalg.qr(eta)[0]
    return eta


def traction_modes(midpoints):
    """Element traction modes (2N, 3): uniform x, uniform y, rotational ``(-y, x)``.

    The rotational mode is about the element midpoints' mean, scaled by their radius.
    """
    return rigid_modes(midpoints, orthonormal=False)


def imbalance_operator(midpoints, lengths):
    """Matrix ``E`` (3, 2N): ``E @ T = (F_x, F_y, M_z)`` for per-element tractions ``T``.

    ``F`` (N) is the net force ``sum_e t_e l_e``; ``M_z`` (N m) the net moment about the
    origin of the local frame, ``sum_e (x_e t_ey - y_e t_ex) l_e`` (exact for a constant
    traction on a straight element with midpoint ``(x_e, y_e)``).
    """
    x = np.asarray(midpoints, float)
    l = np.asarray(lengths, float)
    E = np.zeros((3, 2 * x.shape[0]))
    E[0, 0::2] = l
    E[1, 1::2] = l
    E[2, 0::2] = -x[:, 1] * l
    E[2, 1::2] = x[:, 0] * l
    return E


def net_load(traction, midpoints, lengths):
    """Net force (2,) N and moment (float) N m about the origin of element tractions.

    Parameters
    ----------
    traction : (N, 2) array_like
        Per-element traction, Pa (force per unit length per unit thickness).
    """
    t = np.asarray(traction, float).reshape(-1)
    v = imbalance_operator(midpoints, lengths) @ t
    return v[:2].copy(), float(v[2])


def balancing_factors(midpoints, lengths):
    """Low-rank factors of :func:`balancing_projection`: ``P = I - D W``.

    Returns
    -------
    D : (2N, 3) ndarray
        Correction traction modes (:func:`traction_modes`).
    W : (3, 2N) ndarray
        ``(E D)^{-1} E``: the mode amplitudes that carry the imbalance of ``T``.
    """
    E = imbalance_operator(midpoints, lengths)
    D = traction_modes(midpoints)
    return D, np.linalg.solve(E @ D, E)


def apply_balancing(X, factors, inplace=False):
    """``X @ P`` for a matrix ``X`` (k, 2N) without forming ``P``.

    With ``inplace`` ``X`` is overwritten (in blocks of rows: no temporary of its size).
    """
    D, W = factors
    if not inplace:
        return X - (X @ D) @ W
    XD = X @ D
    blk = max(64, min(X.shape[0] // 8 + 1, 2 ** 22 // max(X.shape[1], 1)))
    for s in range(0, X.shape[0], blk):
        X[s:s + blk] -= XD[s:s + blk] @ W
    return X


def balancing_projection(midpoints, lengths):
    """Projection ``P`` (2N, 2N) onto self-equilibrated element tractions.

    ``P T = T - D (E D)^{-1} E T`` with ``D`` = :func:`traction_modes` and ``E`` =
    :func:`imbalance_operator`: the correction is the uniform plus rotational traction
    of least ``sum_e l_e |t_e|^2`` carrying the net force and moment of ``T``. ``E P = 0``
    and ``P T = T`` for a balanced ``T``.
    """
    D, W = balancing_factors(midpoints, lengths)
    return np.eye(D.shape[0]) - D @ W


class RegularisedSolver:
    """Factorised pure-traction solve ``A U = B T`` without rigid-body motion.

    Parameters
    ----------
    A : (2n, 2n) ndarray
    B : (2n, 2N) ndarray
    nodes : (n, 2) ndarray
        Displacement nodes (collocation points), m.
    midpoints : (N, 2) ndarray
        Element midpoints (for the Lutz traction modes), m.
    method : {"bordered", "lutz"}
    """

    def __init__(self, A, B, nodes, midpoints, method="bordered"):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.method = method
        self.B = B
        self.eta = rigid_modes(nodes)
        n2 = A.shape[0]
        scale = float(max(A.max(), -A.min()))           # max |A| without a temporary
        # the matrices are built in Fortran order and factorised in place: no copy of
        # their size at the solver's memory peak (pybsem.bem.memory.dense_memory)
        if method == "bordered":
            M = np.zeros((n2 + 3, n2 + 3), order="F")
            M[:n2, :n2] = A
            M[:n2, n2:] = scale * self.eta
            M[n2:, :n2] = self.eta.T
            self._lu = sla.lu_factor(M, overwrite_a=True)
        else:
            J = B @ traction_modes(midpoints)
            J *= scale / np.max(np.abs(J))
            C = (self.eta @ J.T).T                       # = J eta^T, Fortran order
            C += A
            self._lu = sla.lu_factor(C, overwrite_a=True)
        self.n2 = n2

    def solve(self, rhs):
        """Solve for the boundary displacement given ``rhs = B T`` (2n,) or (2n, k)."""
        rhs = np.asarray(rhs, float)
        if self.method == "bordered":
            # the padded right-hand side is a Fortran-ordered temporary solved in place
            # (no further copy of its size)
            full = np.zeros((self.n2 + 3,) + rhs.shape[1:], order="F")
            full[:self.n2] = rhs
            return sla.lu_solve(self._lu, full, overwrite_b=True)[:self.n2]
        return sla.lu_solve(self._lu, rhs)

    def traction_to_displacement(self):
        """The dense operator ``X`` (2n, 2N) with ``U = X T``."""
        return self.solve(self.B)
