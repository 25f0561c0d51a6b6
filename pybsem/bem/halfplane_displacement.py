"""Displacements of the half-plane particular solutions (:mod:`pybsem.bem.halfplane`).

A point force ``F`` (per unit thickness) applied to a half-plane at ``O`` whose inward unit
normal is ``nu``, plane strain with shear modulus ``G`` and ``kappa = 3 - 4 nu_k``
(``nu_k`` the kernel's Poisson ratio, :func:`pybsem.bem.assembly.effective_poisson`:
plane stress too). With ``x = p - O``, ``r = |x|``, ``F_perp = (-F_y, F_x)`` and ``beta``
the angle from ``nu`` to ``x`` (counter-clockwise, in (-pi, pi]: continuous inside the
half-plane, the cut along the outward normal), Flamant's displacement (the stress function
``C r theta sin theta`` of Barber, *Elasticity*, 12.3, written in vectors) is

    u(x) = -1/(4 pi G) [ (kappa + 1) ln(r / ell) F + (kappa - 1) beta F_perp
                         - 2 (F . x) x / r^2 ]

up to a rigid-body translation (``ell`` a length; changing it, or measuring the angle from
another fixed direction, translates the field). Its strains give
``sigma = -(2/pi) (F . x) x x / r^4`` by Hooke's law (tested).

An elliptic strip (half-width ``w``, peaks ``p0`` pressure along ``nu``, ``q0`` shear
along ``tau``) is the point force integrated over it: Gauss-Chebyshev quadrature of the
second kind with ``STRIP_NODES`` nodes (``int_-w^w sqrt(1 - s^2/w^2) f(s) ds = w sum_i
pi/(n+1) sin^2 t_i f(w cos t_i)``): to rounding at points farther than about ``w`` from
the strip; closer, the log singularity of ``f`` limits it (a fraction of the local
displacement variation over ``w / STRIP_NODES``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import _backend

__all__ = ["flamant_displacement", "strip_displacement", "STRIP_NODES"]

STRIP_NODES = 64


def flamant_displacement_numpy(points, origins, forces, inwards, G, kappa, ell):
    """Summed displacement (m, 2) of point forces (k, 2) at ``origins`` (k, 2) on
    half-planes with inward unit normals ``inwards`` (k, 2), at ``points`` (m, 2), m per
    (N/m) / Pa (module docstring). Infinite at an origin."""
    p = np.asarray(points, float).reshape(-1, 2)
    o, f, v = (np.asarray(a, float).reshape(-1, 2) for a in (origins, forces, inwards))
    x = p[:, None, :] - o[None]                                       # (m, k, 2)
    r2 = (x * x).sum(-1)
    beta = np.arctan2(x[..., 1] * v[None, :, 0] - x[..., 0] * v[None, :, 1],
                      (x * v[None]).sum(-1))
    fx = (x * f[None]).sum(-1) / r2
    fp = np.stack([-f[:, 1], f[:, 0]], -1)[None]
    u = (0.5 * (kappa + 1.0) * np.log(r2 / ell ** 2))[..., None] * f[None] \
        + ((kappa - 1.0) * beta)[..., None] * fp - 2.0 * fx[..., None] * x
    return -u.sum(1) / (4.0 * math.pi * G)


@numba.njit(cache=True)
def _flamant_u_loop(p, o, f, v, G, kappa, ell, out):
    c0 = -1.0 / (4.0 * math.pi * G)
    for c in range(o.shape[0]):
        for a in range(p.shape[0]):
            dx, dy = p[a, 0] - o[c, 0], p[a, 1] - o[c, 1]
            r2 = dx * dx + dy * dy
            beta = math.atan2(dy * v[c, 0] - dx * v[c, 1], dx * v[c, 0] + dy * v[c, 1])
            lg = 0.5 * (kappa + 1.0) * math.log(r2 / (ell * ell))
            fx = (dx * f[c, 0] + dy * f[c, 1]) / r2
            out[a, 0] += c0 * (lg * f[c, 0] - (kappa - 1.0) * beta * f[c, 1] - 2.0 * fx * dx)
            out[a, 1] += c0 * (lg * f[c, 1] + (kappa - 1.0) * beta * f[c, 0] - 2.0 * fx * dy)


def flamant_displacement_numba(points, origins, forces, inwards, G, kappa, ell):
    """Numba twin of :func:`flamant_displacement_numpy`."""
    c = np.ascontiguousarray
    p = c(points, float).reshape(-1, 2)
    out = np.zeros((p.shape[0], 2))
    _flamant_u_loop(p, c(origins, float).reshape(-1, 2), c(forces, float).reshape(-1, 2),
                    c(inwards, float).reshape(-1, 2), float(G), float(kappa), float(ell),
                    out)
    return out


def flamant_displacement(points, origins, forces, inwards, G, kappa, ell, backend="numba"):
    """Displacement (m, 2) of point forces on half-planes (module docstring)."""
    return _backend(backend, flamant_displacement_numba, flamant_displacement_numpy)(
        points, origins, forces, inwards, G, kappa, ell)


def strip_displacement(points, origins, tangents, inwards, half_widths, p0, q0, G, kappa,
                       ell, backend="numba"):
    """Summed displacement (m, 2) of elliptic strips (the arguments of
    :func:`pybsem.bem.halfplane.strip_stress`): the point force integrated over each by
    ``STRIP_NODES``-point Gauss-Chebyshev quadrature (module docstring)."""
    n = STRIP_NODES
    t = np.arange(1, n + 1) * math.pi / (n + 1)
    u, wt = np.cos(t), math.pi / (n + 1) * np.sin(t) ** 2
    o, T, V = (np.asarray(a, float).reshape(-1, 2) for a in (origins, tangents, inwards))
    w, P, Q = (np.broadcast_to(np.asarray(a, float), (o.shape[0],))
               for a in (half_widths, p0, q0))
    src = (o[:, None, :] + (w[:, None] * u[None, :])[..., None] * T[:, None, :])
    frc = (w[:, None] * wt[None, :])[..., None] * (P[:, None, None] * V[:, None, :]
                                                    + Q[:, None, None] * T[:, None, :])
    nrm = np.repeat(V, n, axis=0)
    return flamant_displacement(points, src.reshape(-1, 2), frc.reshape(-1, 2), nrm, G,
                                kappa, ell, backend)
