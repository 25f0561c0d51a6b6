"""Frames: the 2D rotation, local/global transforms of contacts, stress rotation and
principal stresses.

A particle at centroid ``s`` with orientation ``theta`` maps its local frame to the global
one by ``X = s + R(theta) x`` (``docs/contact-model.md`` section 1). Stresses are
``(m, 3)`` arrays ``sigma_xx, sigma_yy, sigma_xy`` (Pa, tension positive).

Public API::

    rotation(theta) -> (2, 2)                          # R(theta)
    to_local(points, forces, position, theta)          # global contact rows -> local frame
    to_global(points, position, theta, out=None)       # local points -> global
    rotate_stress(sigma, theta, out=None)              # local -> global: R s R^T
    principal_stresses(sigma) -> (m, 3)                # sigma_1, sigma_2, angle of sigma_1

``theta`` is one angle, or an array of angles that broadcasts against the rows (``(m,)``
for ``(m, 2)`` points or ``(m, 3)`` tensors, ``(k, 1)`` for a batch ``(k, m, .)`` of k
particles). The cosines and sines are taken entry by entry with ``math`` and the formulas
are the same, so a batch gives bitwise the rows of one call per particle. Give one angle
per particle (``(k, 1)``), not one per point: each entry costs a ``math.cos`` call.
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
    """cos and sin of a scalar or of each entry of an array, in its shape (``math``, entry
    by entry, so that a batch gives the same bits as one particle at a time)."""
    if np.ndim(theta) == 0:
        t = float(theta)
        return math.cos(t), math.sin(t)
    a = np.asarray(theta, dtype=float)
    t = a.reshape(-1).tolist()
    return (np.array([math.cos(x) for x in t]).reshape(a.shape),
            np.array([math.sin(x) for x in t]).reshape(a.shape))


def _rows_out(out, shape):
    """``out`` (any float type: each value is rounded once into it) or a new float64
    array of ``shape``."""
    if out is None:
        return np.empty(shape)
    if out.shape != shape:
        raise ValueError(f"out has the shape {out.shape}, expected {shape}")
    return out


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


def to_global(points, position, theta, out=None):
    """Local points to the global frame: ``X = s + R(theta) x``.

    Parameters
    ----------
    points : (m, 2) or (..., m, 2) array_like
        Local points (m); a vector such as a force with a zero ``position``.
    position : (2,) or (..., 2) array_like
        The centroid ``s`` (m): one for all rows, or broadcasting against the rows
        (``(m, 2)`` one per row, ``(k, 1, 2)`` one per particle of a ``(k, m, 2)`` batch).
    theta : float or array_like
        Orientation (rad): one, or broadcasting against ``points[..., 0]``.
    out : ndarray, optional
        The result's array (any float type; each value is rounded once into it).

    Returns
    -------
    ndarray, the broadcast shape of the rows with 2 columns
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    s = np.asarray(position, dtype=float)
    c, sn = _cos_sin(theta)
    px, py = p[..., 0], p[..., 1]
    sx, sy = s[..., 0], s[..., 1]
    shape = np.broadcast_shapes(px.shape, np.shape(sx), np.shape(c)) + (2,)
    out = _rows_out(out, shape)
    out[..., 0] = sx + c * px - sn * py
    out[..., 1] = sy + sn * px + c * py
    return out


def rotate_stress(sigma, theta, out=None):
    """Rotate stress tensors from the local frame to the global one: ``R s R^T``.

    Parameters
    ----------
    sigma : (m, 3) or (..., m, 3) array_like
        ``sigma_xx, sigma_yy, sigma_xy`` in the local frame, Pa.
    theta : float or array_like
        The orientation, rad (``R = R(theta)``): one, or broadcasting against
        ``sigma[..., 0]`` (``(m,)`` one per row, ``(k, 1)`` one per particle of a
        ``(k, m, 3)`` batch). ``-theta`` rotates global tensors back to the local frame.
    out : ndarray, optional
        The result's array (any float type; each value is rounded once into it).

    Returns
    -------
    (m, 3) ndarray
        ``xx = c^2 sxx + s^2 syy - 2 c s sxy``, ``yy = s^2 sxx + c^2 syy + 2 c s sxy``,
        ``xy = c s (sxx - syy) + (c^2 - s^2) sxy``.
    """
    s = np.atleast_2d(np.asarray(sigma, dtype=float))
    c, si = _cos_sin(theta)
    c2, s2, cs = c * c, si * si, c * si
    sxx, syy, sxy = s[..., 0], s[..., 1], s[..., 2]
    out = _rows_out(out, np.broadcast_shapes(sxx.shape, np.shape(c)) + (3,))
    out[..., 0] = c2 * sxx + s2 * syy - 2.0 * cs * sxy
    out[..., 1] = s2 * sxx + c2 * syy + 2.0 * cs * sxy
    out[..., 2] = cs * (sxx - syy) + (c2 - s2) * sxy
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
