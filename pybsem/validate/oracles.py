"""Closed-form stress fields of plane elasticity used as oracles for the BEM (Hondros'
Brazilian disk, Flamant's diametral point loads, a constant stress).

Independent of the BEM code: numpy and the frame rotations of :mod:`pybsem.frames`. Stress is returned as ``(m, 3)`` arrays of
``(sigma_xx, sigma_yy, sigma_xy)``, tension positive, in the units of the load (Pa when
``p`` is a pressure in Pa, or ``P`` a force per unit thickness in N/m).

Conventions (all functions): the disk of radius ``R`` is centred at the origin and loaded
along the y axis (the *loaded diameter* is x = 0).

- :func:`hondros_diameter`: the Brazilian disk (radial pressure ``p`` on two opposite arcs
  of half-angle ``alpha`` centred on (0, +-R)), closed form along the loaded diameter.
- :func:`hondros_field`: the same problem everywhere inside the disk, by superposing
  rotated diametral point-load pairs over the loaded arc (Gauss-Legendre in the arc angle).
  Agrees with :func:`hondros_diameter` on the diameter (tests), and gives the full field.
- :func:`diametral_point_loads`: the Flamant superposition for two opposite point loads
  ``P`` at (0, +-R) pushing towards the centre.
- :func:`patch_field`: a constant stress tensor.
"""

from __future__ import annotations

import math

import numpy as np

from ..frames import rotate_stress, rotation

__all__ = [
    "hondros_centre",
    "hondros_diameter",
    "hondros_field",
    "diametral_point_loads",
    "rotated_diametral_point_loads",
    "patch_field",
    "patch_tractions",
]


def hondros_centre(p: float, alpha: float) -> tuple[float, float]:
    """(sigma_xx, sigma_yy) at the centre of the Brazilian disk (sigma_xy = 0).

    sigma_xx = (2p/pi)(sin 2a - a) > 0 (tension across the loaded diameter),
    sigma_yy = -(2p/pi)(sin 2a + a) < 0.
    """
    s2 = math.sin(2.0 * alpha)
    return (2.0 * p / math.pi) * (s2 - alpha), -(2.0 * p / math.pi) * (s2 + alpha)


def hondros_diameter(r, p: float, R: float, alpha: float) -> np.ndarray:
    """Hondros' stresses on the loaded diameter at signed distance ``r`` from the centre.

    Returns ``(m, 3)``: sigma_xx (the stress across the diameter, the tensile one at the
    centre), sigma_yy (along the diameter), sigma_xy = 0. Valid for |r| < R.
    """
    x = np.asarray(r, dtype=float).ravel() / R
    x2 = x * x
    a = alpha
    frac = (1.0 - x2) * math.sin(2.0 * a) / (1.0 - 2.0 * x2 * math.cos(2.0 * a) + x2 * x2)
    at = np.arctan((1.0 + x2) / (1.0 - x2) * math.tan(a))
    out = np.zeros((x.size, 3))
    out[:, 0] = (2.0 * p / math.pi) * (frac - at)
    out[:, 1] = -(2.0 * p / math.pi) * (frac + at)
    return out


def diametral_point_loads(points, P: float, R: float) -> np.ndarray:
    """Two opposite point loads P (force per unit thickness) at (0, +-R), towards the centre.

    Flamant superposition plus the isotropic tension P/(pi R) that cancels the boundary
    traction left on the circle. Singular at the load points.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    x, y = pts[:, 0], pts[:, 1]
    r1sq = x * x + (R - y) ** 2
    r2sq = x * x + (R + y) ** 2
    r14, r24 = r1sq * r1sq, r2sq * r2sq
    c = 2.0 * P / math.pi
    out = np.empty((pts.shape[0], 3))
    out[:, 0] = -c * (x * x * (R - y) / r14 + x * x * (R + y) / r24 - 1.0 / (2.0 * R))
    out[:, 1] = -c * ((R - y) ** 3 / r14 + (R + y) ** 3 / r24 - 1.0 / (2.0 * R))
    out[:, 2] = c * (x * (R - y) ** 2 / r14 - x * (R + y) ** 2 / r24)
    return out


def rotated_diametral_point_loads(points, P: float, R: float, theta: float) -> np.ndarray:
    """:func:`diametral_point_loads` with the loaded diameter rotated by ``theta`` (CCW).

    The loads sit at R(-sin theta, cos theta) and its opposite.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    # the points in the frame where the loads are on the y axis: R(-theta) x = x . R(theta)
    local = pts @ rotation(theta)
    return rotate_stress(diametral_point_loads(local, P, R), theta)


def hondros_field(points, p: float, R: float, alpha: float, n_quad: int = 64) -> np.ndarray:
    """The Brazilian disk's full stress field, by superposition of diametral point-load pairs.

    A pressure p on the arc |theta| <= alpha around (0, R) and the opposite arc is the
    integral over theta of diametral pairs of loads p R dtheta rotated by theta. The
    integrand is smooth inside the disk; ``n_quad`` Gauss-Legendre points in
    [-alpha, alpha] (composite, 4 panels) converge to ~1e-12 away from the loaded arcs.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    xg, wg = np.polynomial.legendre.leggauss(max(n_quad // 4, 2))
    edges = np.linspace(-alpha, alpha, 5)
    out = np.zeros((pts.shape[0], 3))
    for lo, hi in zip(edges[:-1], edges[1:]):
        half = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        for xi, wi in zip(xg, wg):
            th = mid + half * xi
            out += (wi * half) * rotated_diametral_point_loads(pts, p * R, R, th)
    return out


def patch_field(points, sigma0) -> np.ndarray:
    """The constant stress ``sigma0 = (sxx, syy, sxy)`` at every point."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    return np.tile(np.asarray(sigma0, dtype=float), (pts.shape[0], 1))


def patch_tractions(normals, sigma0) -> np.ndarray:
    """Tractions t = sigma0 . n for outward unit normals ``normals`` (n, 2)."""
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    sxx, syy, sxy = sigma0
    return np.column_stack([sxx * n[:, 0] + sxy * n[:, 1], sxy * n[:, 0] + syy * n[:, 1]])
