"""Frames: the 2D rotation, local/global transforms of contacts, stress rotation and
principal stresses.

A particle at centroid ``s`` with orientation ``theta`` maps its local frame to the global
one by ``X = s + R(theta) x`` (``docs/contact-model.md`` section 1). Stresses are
``(m, 3)`` arrays ``sigma_xx, sigma_yy, sigma_xy`` (Pa, tension positive).

Public API::

    rotation(theta) -> (2, 2)                          # R(theta)
    to_local(points, forces, position, theta)          # global contact rows -> local frame
    to_global(points, position, theta)                 # local points -> global
    rotate_stress(sigma, theta)                        # local -> global: R s R^T
    principal_stresses(sigma) -> (m, 3)                # sigma_1, sigma_2, angle of sigma_1
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotation", "to_local", "to_global", "rotate_stress", "principal_stresses"]


def rotation(theta: float) -> np.ndarray:
    """R(theta) = [[cos, -sin], [sin, cos]]: local to global, ``X = s + R(theta) x``."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _cos_sin(theta):
    """cos and sin of a scalar or of each entry of an array (``math``, entry by entry, so
    that a batch gives the same bits as one particle at a time)."""
    if np.ndim(theta) == 0:
        t = float(theta)
        return math.cos(t), math.sin(t)
    t = np.asarray(theta, dtype=float).reshape(-1).tolist()
    return (np.array([math.cos(x) for x in t]), np.array([math.sin(x) for x in t]))


def to_local(points, forces, position, theta):
    """Global contact points and forces to the particle's local frame.

    ``x = R(-theta) (X - s)``, ``f_local = R(-theta) f``.

    Parameters
    ----------
    points, forces : (k, 2) array_like
        Global contact points (m) and forces (N).
    position : (2,) or (k, 2) array_like
        The particle's centroid ``s`` (m), one for all rows or one per row.
    theta : float or (k,) array_like
        Orientation (rad), one for all rows or one per row.

    Returns
    -------
    points_local, forces_local : (k, 2) ndarrays
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    f = np.atleast_2d(np.asarray(forces, dtype=float))
    s = np.asarray(position, dtype=float)
    co, si = _cos_sin(theta)
    if s.ndim == 1:
        dx, dy = p[:, 0] - s[0], p[:, 1] - s[1]
    else:
        dx, dy = p[:, 0] - s[:, 0], p[:, 1] - s[:, 1]
    fx, fy = f[:, 0], f[:, 1]
    # R(-theta) = [[c, s], [-s, c]]
    pts = np.column_stack([co * dx + si * dy, -si * dx + co * dy])
    frc = np.column_stack([co * fx + si * fy, -si * fx + co * fy])
    return pts, frc


def to_global(points, position, theta):
    """Local points (m, 2) to the global frame: ``X = s + R(theta) x``.

    ``position`` (2,) is the particle's centroid (zeros for a vector such as a force).
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    s = np.asarray(position, dtype=float)
    c, sn = math.cos(theta), math.sin(theta)
    return np.column_stack([s[0] + c * p[:, 0] - sn * p[:, 1],
                            s[1] + sn * p[:, 0] + c * p[:, 1]])


def rotate_stress(sigma, theta):
    """Rotate stress tensors from the local frame to the global one: ``R s R^T``.

    Parameters
    ----------
    sigma : (m, 3) array_like
        ``sigma_xx, sigma_yy, sigma_xy`` in the local frame, Pa.
    theta : float
        The particle's orientation, rad (``R = R(theta)``).

    Returns
    -------
    (m, 3) ndarray
        ``xx = c^2 sxx + s^2 syy - 2 c s sxy``, ``yy = s^2 sxx + c^2 syy + 2 c s sxy``,
        ``xy = c s (sxx - syy) + (c^2 - s^2) sxy``.
    """
    s = np.atleast_2d(np.asarray(sigma, dtype=float))
    c, si = math.cos(theta), math.sin(theta)
    c2, s2, cs = c * c, si * si, c * si
    out = np.empty_like(s)
    out[:, 0] = c2 * s[:, 0] + s2 * s[:, 1] - 2.0 * cs * s[:, 2]
    out[:, 1] = s2 * s[:, 0] + c2 * s[:, 1] + 2.0 * cs * s[:, 2]
    out[:, 2] = cs * (s[:, 0] - s[:, 1]) + (c2 - s2) * s[:, 2]
    return out


def principal_stresses(sigma):
    """Principal stresses and the direction of the larger one.

    Parameters
    ----------
    sigma : (m, 3) array_like
        ``sigma_xx, sigma_yy, sigma_xy`` (Pa, tension positive).

    Returns
    -------
    (m, 3) ndarray
        ``sigma_1 >= sigma_2`` (Pa), ``sigma_{1,2} = c +- r`` with
        ``c = (sxx + syy) / 2``, ``r = hypot((sxx - syy) / 2, sxy)``, and the angle of the
        ``sigma_1`` direction from the x axis of sigma's frame,
        ``atan2(2 sxy, sxx - syy) / 2`` (rad, in (-pi/2, pi/2]).
    """
    s = np.atleast_2d(np.asarray(sigma, dtype=float))
    c = 0.5 * (s[:, 0] + s[:, 1])
    r = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    th = 0.5 * np.arctan2(2.0 * s[:, 2], s[:, 0] - s[:, 1])
    th = np.where(th <= -0.5 * np.pi, th + np.pi, th)
    return np.column_stack([c + r, c - r, th])
