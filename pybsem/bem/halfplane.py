"""Particular solutions of a loaded half-plane: the singular parts of contact loads.

Plane strain, tension positive, forces per unit thickness (N/m). A load acts on the
straight boundary of a half-plane through the point ``O``; ``x = p - O`` (pointing into
the body), ``r = |x|``. The stress of a traction-loaded half-plane depends on neither G
nor nu.

Point force ``F`` applied **to** the body at ``O`` (Flamant, with Cerruti's tangential
part; Johnson, *Contact Mechanics*, 2.15-2.20), for any direction of ``F``:

    sigma_ij(x) = -(2 / pi) (F . x) x_i x_j / r^4

purely radial; its traction on the straight boundary is zero except at ``O``.

Elliptic strip loads on ``|s| <= w`` of the boundary line (local axes: ``s`` along the
unit tangent ``tau``, ``z`` the depth along the inward normal ``nu``), a pressure
``p(s) = p0 sqrt(1 - s^2/w^2)`` pushing into the body and a shear
``q(s) = q0 sqrt(1 - s^2/w^2)`` along ``+tau`` (Johnson 4.49 and 7.6-7.7, McEwen):

    m^2 = (R + A) / 2,  n^2 = (R - A) / 2,  A = w^2 - s^2 + z^2,
    R = sqrt(A^2 + 4 s^2 z^2),  m >= 0,  sign(n) = sign(s)

    pressure:  sigma_s = -(p0/w) [ m (1 + (z^2 + n^2)/(m^2 + n^2)) - 2 z ]
               sigma_z = -(p0/w)   m (1 - (z^2 + n^2)/(m^2 + n^2))
               tau_sz  = -(p0/w)   n (m^2 - z^2)/(m^2 + n^2)
    shear:     sigma_s =  (q0/w) [ n (2 + (m^2 - z^2)/(m^2 + n^2)) - 2 s ]
               sigma_z = -(q0/w)   n (m^2 - z^2)/(m^2 + n^2)
               tau_sz  = -(q0/w) [ m (1 + (z^2 + n^2)/(m^2 + n^2)) - 2 z ]

(Johnson's signs refer to his axes; these are for ``s`` along ``tau``, ``z`` along
``nu`` and were checked against the integral of the Flamant kernel over the strip,
``tests/test_bem_loads.py``; at the surface the shear gives ``sigma_s = -2 q0 s / w``:
tension ``2 q0`` at the trailing edge ``s = -w``). Hertz line contact = one pressure strip of half-width
``b``; Cattaneo-Mindlin partial slip = a shear strip ``(b, mu p0)`` minus a shear strip
``(c, mu p0 c / b)`` (``contact-loads.md`` section 3).

Kernels: ``*_numba`` compiled loops and ``*_numpy`` vectorised twins, chosen with
``backend=``; they agree to rounding (tested).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import _backend

__all__ = ["flamant_stress", "flamant_traction", "flamant_stress_groups",
           "flamant_element_forces", "strip_stress", "strip_stress_groups", "strip_traction",
           "strip_stress_local", "flamant_strip_quadrature", "hertz_half_width",
           "mindlin_stick_half_width"]

_njit = numba.njit(cache=True, fastmath=False)
_TWO_PI = 2.0 / math.pi


# ---------------------------------------------------------------------------------------
# Flamant-Cerruti point force
# ---------------------------------------------------------------------------------------
def flamant_stress_numpy(points, origins, forces):
    """Sum of the Flamant fields of forces ``forces`` (k, 2) at ``origins`` (k, 2), at
    ``points`` (m, 2): (m, 3) = xx, yy, xy, Pa per (N/m). Infinite at an origin."""
    p = np.asarray(points, float)
    o = np.asarray(origins, float).reshape(-1, 2)
    f = np.asarray(forces, float).reshape(-1, 2)
    x = p[:, None, :] - o[None, :, :]                     # (m, k, 2)
    r2 = (x * x).sum(-1)
    c = -_TWO_PI * (x * f[None]).sum(-1) / (r2 * r2)      # (m, k)
    return np.column_stack([(c * x[..., 0] ** 2).sum(1), (c * x[..., 1] ** 2).sum(1),
                            (c * x[..., 0] * x[..., 1]).sum(1)])


@_njit
def _flamant_loop(p, o, f, out):
    for a in range(p.shape[0]):
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        for c in range(o.shape[0]):
            dx = p[a, 0] - o[c, 0]
            dy = p[a, 1] - o[c, 1]
            r2 = dx * dx + dy * dy
            g = -_TWO_PI * (f[c, 0] * dx + f[c, 1] * dy) / (r2 * r2)
            sxx += g * dx * dx
            syy += g * dy * dy
            sxy += g * dx * dy
        out[a, 0] += sxx
        out[a, 1] += syy
        out[a, 2] += sxy


def flamant_stress_numba(points, origins, forces):
    """Numba twin of :func:`flamant_stress_numpy`."""
    p = np.ascontiguousarray(points, float).reshape(-1, 2)
    out = np.zeros((p.shape[0], 3))
    _flamant_loop(p, np.ascontiguousarray(origins, float).reshape(-1, 2),
                  np.ascontiguousarray(forces, float).reshape(-1, 2), out)
    return out


def flamant_stress(points, origins, forces, backend="numba"):
    """Stress (m, 3) of point forces on a half-plane boundary (module docstring)."""
    return _backend(backend, flamant_stress_numba, flamant_stress_numpy)(
        points, origins, forces)


def flamant_traction(points, normals, origins, forces):
    """Traction ``sigma . n`` (m, 2) of the summed Flamant fields at boundary points
    ``points`` (m, 2) with unit outward normals ``normals`` (m, 2):
    ``t = -(2/pi) sum_c (F_c . x)(x . n) x / r^4``, ``x = p - O_c``."""
    p = np.asarray(points, float)
    n = np.asarray(normals, float)
    o = np.asarray(origins, float).reshape(-1, 2)
    f = np.asarray(forces, float).reshape(-1, 2)
    x = p[:, None, :] - o[None, :, :]
    r2 = (x * x).sum(-1)
    c = -_TWO_PI * (x * f[None]).sum(-1) * (x * n[:, None, :]).sum(-1) / (r2 * r2)
    return (c[..., None] * x).sum(1)


# ---------------------------------------------------------------------------------------
# elliptic strip loads (Hertz pressure, Mindlin shear)
# ---------------------------------------------------------------------------------------
def _mn(s, z, w):
    """McEwen's m >= 0 and n (sign of s), without cancellation."""
    A = w * w - s * s + z * z
    R = np.sqrt(A * A + 4.0 * s * s * z * z)
    sz2 = s * s * z * z
    with np.errstate(invalid="ignore", divide="ignore"):
        m2 = np.where(A >= 0, 0.5 * (R + A), np.where(R - A > 0, 2.0 * sz2 / (R - A), 0.0))
        n2 = np.where(A < 0, 0.5 * (R - A), np.where(R + A > 0, 2.0 * sz2 / (R + A), 0.0))
    return np.sqrt(m2), np.copysign(np.sqrt(n2), s)


def strip_stress_local(s, z, w, p0, q0):
    """Stress of an elliptic strip (half-width ``w``, pressure peak ``p0``, shear peak
    ``q0``) in the strip's axes: ``(sigma_s, sigma_z, tau_sz)`` at local ``(s, z)``,
    ``z >= 0`` (module docstring). Broadcasts."""
    s = np.asarray(s, float)
    z = np.asarray(z, float)
    m, n = _mn(s, z, w)
    d = m * m + n * n
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(d > 0, (z * z + n * n) / d, 0.0)        # (z^2 + n^2) / (m^2 + n^2)
        h = np.where(d > 0, (m * m - z * z) / d, 0.0)        # (m^2 - z^2) / (m^2 + n^2)
    ss = -(p0 / w) * (m * (1.0 + g) - 2.0 * z) + (q0 / w) * (n * (2.0 + h) - 2.0 * s)
    sz = -(p0 / w) * m * (1.0 - g) - (q0 / w) * n * h
    tsz = -(p0 / w) * n * h - (q0 / w) * (m * (1.0 + g) - 2.0 * z)
    return ss, sz, tsz


def _strip_global(points, origin, tangent, inward, w, p0, q0):
    p = np.asarray(points, float)
    x = p - np.asarray(origin, float)[None, :]
    s = x @ tangent
    z = np.maximum(x @ inward, 0.0)
    ss, sz, tsz = strip_stress_local(s, z, w, p0, q0)
    t, v = tangent, inward
    xx = ss * t[0] * t[0] + sz * v[0] * v[0] + 2.0 * tsz * t[0] * v[0]
    yy = ss * t[1] * t[1] + sz * v[1] * v[1] + 2.0 * tsz * t[1] * v[1]
    xy = ss * t[0] * t[1] + sz * v[0] * v[1] + tsz * (t[0] * v[1] + t[1] * v[0])
    return np.column_stack([xx, yy, xy])


def strip_stress(points, origins, tangents, inwards, half_widths, p0, q0):
    """Summed stress (m, 3) of elliptic strips at points (m, 2), global axes.

    Strip ``c`` is centred at ``origins[c]`` on the line along unit ``tangents[c]``,
    ``inwards[c]`` the unit inward normal (into the body), half-width
    ``half_widths[c]``, pressure peak ``p0[c]`` (> 0 compresses) and shear peak ``q0[c]``
    (along ``+tangents[c]``). Points behind a strip's line (outside its half-plane)
    are evaluated at their projection on it (``z = 0``): they do not occur for a convex
    body loaded on its boundary.
    """
    p = np.asarray(points, float).reshape(-1, 2)
    out = np.zeros((p.shape[0], 3))
    o = np.asarray(origins, float).reshape(-1, 2)
    T = np.asarray(tangents, float).reshape(-1, 2)
    V = np.asarray(inwards, float).reshape(-1, 2)
    w, P, Q = (np.broadcast_to(np.asarray(a, float), (o.shape[0],))
               for a in (half_widths, p0, q0))
    for c in range(o.shape[0]):
        out += _strip_global(p, o[c], T[c], V[c], w[c], P[c], Q[c])
    return out


def strip_traction(points, normals, origins, tangents, inwards, half_widths, p0, q0):
    """Traction ``sigma . n`` (m, 2) of the summed strips at boundary points with unit
    outward normals ``normals`` (m, 2)."""
    sig = strip_stress(points, origins, tangents, inwards, half_widths, p0, q0)
    n = np.asarray(normals, float).reshape(-1, 2)
    return np.column_stack([sig[:, 0] * n[:, 0] + sig[:, 2] * n[:, 1],
                            sig[:, 2] * n[:, 0] + sig[:, 1] * n[:, 1]])


def flamant_strip_quadrature(points, origin, tangent, inward, w, p0, q0, n=400):
    """Reference twin of :func:`strip_stress` for one strip: the Flamant kernel
    integrated over the strip by Gauss-Chebyshev quadrature of the second kind
    (``int_-1^1 sqrt(1 - u^2) f(u) du = sum_i pi/(n+1) sin^2(t_i) f(cos t_i)``,
    ``t_i = i pi / (n + 1)``). Accurate at points farther than a few ``w / n`` from
    the strip."""
    i = np.arange(1, n + 1)
    t = i * math.pi / (n + 1)
    u, wt = np.cos(t), math.pi / (n + 1) * np.sin(t) ** 2
    tangent = np.asarray(tangent, float)
    inward = np.asarray(inward, float)
    o = np.asarray(origin, float)[None, :] + (w * u)[:, None] * tangent[None, :]
    f = (w * wt)[:, None] * (p0 * inward[None, :] + q0 * tangent[None, :])
    return flamant_stress_numpy(points, o, f)


# ---------------------------------------------------------------------------------------
# Hertz and Mindlin sizes (contact-loads.md sections 2-3)
# ---------------------------------------------------------------------------------------
def hertz_half_width(P, R_star, E_star):
    """Hertz line-contact half-width ``b = sqrt(4 P R* / (pi E*))``, m (P in N/m)."""
    return np.sqrt(4.0 * np.maximum(P, 0.0) * R_star / (math.pi * E_star))


def mindlin_stick_half_width(b, Q, P, mu):
    """Stick-zone half-width ``c = b sqrt(1 - |Q| / (mu P))`` (0 at full slip)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(P > 0, np.abs(Q) / (mu * P), 1.0)
    return b * np.sqrt(np.clip(1.0 - ratio, 0.0, 1.0))


# ---------------------------------------------------------------------------------------
# exact element integrals of the Flamant traction (the remainder load of a point force)
# ---------------------------------------------------------------------------------------
def _element_J(d, u):
    """J0, J1, J2, J3 of ``flamant_element_forces`` at ``u`` (d != 0)."""
    r2 = d * d + u * u
    th = np.arctan(u / d)
    du = d * u / r2
    return 0.5 * (du + th), -0.5 * d * d / r2, 0.5 * (th - du), \
        0.5 * d * (np.log(r2) + d * d / r2)


def flamant_element_forces_numpy(starts, tangents, normals, lengths, origins, forces,
                                 group=None, n_groups=None, collinear_tol=1e-12,
                                 moments=False):
    """``-int_e sigma_c . n ds`` on straight elements for point forces ``F_c`` at ``O_c``.

    On element ``e`` (start ``A``, unit tangent ``tau``, outward normal ``n``, length
    ``L``) ``x = q - O = d n + u tau`` with ``d = (A - O) . n`` constant, ``u`` from
    ``u0 = (A - O) . tau`` to ``u0 + L``; with ``theta = atan(u / d)``:

        -int_e sigma . n ds = (2/pi) [ F_n n J0 + (F_n tau + F_t n) J1 + F_t tau J2 ]_u0^u0+L
        J0 = (d u/(d^2+u^2) + theta)/2,  J1 = -d^2 / (2 (d^2+u^2)),
        J2 = (theta - d u/(d^2+u^2))/2,  F_n = F . n,  F_t = F . tau

    Zero where the element's line passes through ``O`` (``|d| <= collinear_tol L``): the
    Flamant traction vanishes on its half-plane's boundary. Returns (q, N, 2) forces (per
    unit thickness, like ``forces``), or (n_groups, N, 2) summed by ``group`` (q,).

    ``moments=True`` also returns the first Legendre moments ``-int_e sigma . n (2 s/L -
    1) ds`` (same shape; the traction's zero-mean linear part is ``3/L`` of it times
    ``2 s/L - 1``): with ``int t u du = (2/pi) [F_n n d J1 + (F_n tau + F_t n) d J2 +
    F_t tau J3]``, ``J3 = d (ln(d^2+u^2) + d^2/(d^2+u^2)) / 2``, the moment is ``(2/L)
    (int t u du - u_mid int t du)``, ``u_mid = u0 + L/2``.
    """
    o = np.asarray(origins, float).reshape(-1, 2)
    f = np.asarray(forces, float).reshape(-1, 2)
    rel = starts[None] - o[:, None, :]                                # (q, N, 2)
    d = (rel * normals[None]).sum(-1)
    u0 = (rel * tangents[None]).sum(-1)
    col = np.abs(d) <= collinear_tol * lengths[None]
    dd = np.where(col, 1.0, d)
    a0, a1, a2, a3 = _element_J(dd, u0)
    b0, b1, b2, b3 = _element_J(dd, u0 + lengths[None])
    j0, j1, j2, j3 = b0 - a0, b1 - a1, b2 - a2, b3 - a3
    Fn, Ft = f @ normals.T, f @ tangents.T
    n, t = normals[None], tangents[None]
    out = _TWO_PI * ((Fn * j0)[..., None] * n
                     + j1[..., None] * (Fn[..., None] * t + Ft[..., None] * n)
                     + (Ft * j2)[..., None] * t)
    out[col] = 0.0
    res = [out]
    if moments:
        mu = _TWO_PI * ((Fn * dd * j1)[..., None] * n
                        + (dd * j2)[..., None] * (Fn[..., None] * t + Ft[..., None] * n)
                        + (Ft * j3)[..., None] * t)
        um = u0 + 0.5 * lengths[None]
        mom = (2.0 / lengths[None, :, None]) * (mu - um[..., None] * out)
        mom[col] = 0.0
        res.append(mom)
    if group is not None:
        for i, r in enumerate(res):
            g = np.zeros((int(n_groups), starts.shape[0], 2))
            np.add.at(g, np.asarray(group, np.int64), r)
            res[i] = g
    return tuple(res) if moments else res[0]


@_njit
def _element_forces_loop(A, T, Nrm, L, o, f, group, tol, out, mom):
    want = mom.shape[0] > 0
    for c in range(o.shape[0]):
        g = group[c]
        for e in range(A.shape[0]):
            rx = A[e, 0] - o[c, 0]
            ry = A[e, 1] - o[c, 1]
            d = rx * Nrm[e, 0] + ry * Nrm[e, 1]
            if abs(d) <= tol * L[e]:
                continue
            ua = rx * T[e, 0] + ry * T[e, 1]
            ub = ua + L[e]
            ra = d * d + ua * ua
            rb = d * d + ub * ub
            tha = math.atan(ua / d)
            thb = math.atan(ub / d)
            dua = d * ua / ra
            dub = d * ub / rb
            j0 = 0.5 * ((dub + thb) - (dua + tha))
            j1 = -0.5 * d * d * (1.0 / rb - 1.0 / ra)
            j2 = 0.5 * ((thb - dub) - (tha - dua))
            fn = f[c, 0] * Nrm[e, 0] + f[c, 1] * Nrm[e, 1]
            ft = f[c, 0] * T[e, 0] + f[c, 1] * T[e, 1]
            for i in range(2):
                fe = _TWO_PI * (fn * j0 * Nrm[e, i] + j1 * (fn * T[e, i] + ft * Nrm[e, i])
                                + ft * j2 * T[e, i])
                out[g, e, i] += fe
                if want:
                    j3 = 0.5 * d * ((math.log(rb) + d * d / rb) - (math.log(ra) + d * d / ra))
                    mu = _TWO_PI * (fn * d * j1 * Nrm[e, i]
                                    + d * j2 * (fn * T[e, i] + ft * Nrm[e, i])
                                    + ft * j3 * T[e, i])
                    mom[g, e, i] += (2.0 / L[e]) * (mu - (ua + 0.5 * L[e]) * fe)


def flamant_element_forces_numba(starts, tangents, normals, lengths, origins, forces,
                                 group=None, n_groups=None, collinear_tol=1e-12,
                                 moments=False):
    """Numba twin of :func:`flamant_element_forces_numpy`."""
    o = np.ascontiguousarray(origins, float).reshape(-1, 2)
    if group is None:
        group, n_groups = np.arange(o.shape[0]), o.shape[0]
    out = np.zeros((int(n_groups), starts.shape[0], 2))
    mom = np.zeros_like(out) if moments else np.zeros((0, 0, 2))
    _element_forces_loop(np.ascontiguousarray(starts, float),
                         np.ascontiguousarray(tangents, float),
                         np.ascontiguousarray(normals, float),
                         np.ascontiguousarray(lengths, float), o,
                         np.ascontiguousarray(forces, float).reshape(-1, 2),
                         np.ascontiguousarray(group, np.int64), float(collinear_tol), out,
                         mom)
    return (out, mom) if moments else out


def flamant_element_forces(starts, tangents, normals, lengths, origins, forces,
                           group=None, n_groups=None, collinear_tol=1e-12, backend="numba",
                           moments=False):
    """Element integrals of the Flamant traction (:func:`flamant_element_forces_numpy`)."""
    return _backend(backend, flamant_element_forces_numba, flamant_element_forces_numpy)(
        starts, tangents, normals, lengths, origins, forces, group, n_groups, collinear_tol,
        moments)


@numba.njit(cache=True, fastmath=True)   # the hot per-particle loop: 1.8x with SIMD
def _flamant_groups_loop(p, o, f, group, out):
    for c in range(o.shape[0]):
        g = group[c]
        ox = o[c, 0]
        oy = o[c, 1]
        fx = f[c, 0]
        fy = f[c, 1]
        for a in range(p.shape[0]):
            dx = p[a, 0] - ox
            dy = p[a, 1] - oy
            r2 = dx * dx + dy * dy
            s = -_TWO_PI * (fx * dx + fy * dy) / (r2 * r2)
            out[g, a, 0] += s * dx * dx
            out[g, a, 1] += s * dy * dy
            out[g, a, 2] += s * dx * dy


def flamant_stress_groups(points, origins, forces, group, n_groups, backend="numba"):
    """Flamant stresses summed per group: (n_groups, m, 3) at the same points (m, 2)."""
    p = np.ascontiguousarray(points, float).reshape(-1, 2)
    o = np.ascontiguousarray(origins, float).reshape(-1, 2)
    f = np.ascontiguousarray(forces, float).reshape(-1, 2)
    g = np.asarray(group, np.int64)
    out = np.zeros((int(n_groups), p.shape[0], 3))
    if _backend(backend, "numba", "numpy") == "numpy":
        for c in range(o.shape[0]):
            out[g[c]] += flamant_stress_numpy(p, o[c], f[c])
    else:
        _flamant_groups_loop(p, o, f, np.ascontiguousarray(g), out)
    return out


@numba.njit(cache=True, fastmath=True)
def _mn_scalar(s, z, w):
    A = w * w - s * s + z * z
    R = math.sqrt(A * A + 4.0 * s * s * z * z)
    sz2 = s * s * z * z
    if A >= 0:
        m2 = 0.5 * (R + A)
        n2 = 2.0 * sz2 / (R + A) if R + A > 0 else 0.0
    else:
        n2 = 0.5 * (R - A)
        m2 = 2.0 * sz2 / (R - A) if R - A > 0 else 0.0
    return math.sqrt(m2), math.copysign(math.sqrt(n2), s)


@numba.njit(cache=True, fastmath=True)   # the hot per-particle loop of hertz: SIMD
def _strip_groups_loop(p, o, T, V, w, p0, q0, group, out):
    for c in range(o.shape[0]):
        g, ox, oy, wc = group[c], o[c, 0], o[c, 1], w[c]
        tx, ty, vx, vy = T[c, 0], T[c, 1], V[c, 0], V[c, 1]
        a1, b1 = p0[c] / wc, q0[c] / wc
        for a in range(p.shape[0]):
            dx = p[a, 0] - ox
            dy = p[a, 1] - oy
            s = dx * tx + dy * ty
            z = max(dx * vx + dy * vy, 0.0)
            m, n = _mn_scalar(s, z, wc)
            d = m * m + n * n
            gg = (z * z + n * n) / d if d > 0 else 0.0
            hh = (m * m - z * z) / d if d > 0 else 0.0
            ss = -a1 * (m * (1.0 + gg) - 2.0 * z) + b1 * (n * (2.0 + hh) - 2.0 * s)
            sz = -a1 * m * (1.0 - gg) - b1 * n * hh
            tsz = -a1 * n * hh - b1 * (m * (1.0 + gg) - 2.0 * z)
            out[g, a, 0] += ss * tx * tx + sz * vx * vx + 2.0 * tsz * tx * vx
            out[g, a, 1] += ss * ty * ty + sz * vy * vy + 2.0 * tsz * ty * vy
            out[g, a, 2] += ss * tx * ty + sz * vx * vy + tsz * (tx * vy + ty * vx)


def strip_stress_groups(points, origins, tangents, inwards, half_widths, p0, q0, group,
                        n_groups, backend="numba"):
    """Strip stresses (:func:`strip_stress`) summed per group: (n_groups, m, 3)."""
    p = np.ascontiguousarray(points, float).reshape(-1, 2)
    o = np.ascontiguousarray(origins, float).reshape(-1, 2)
    T = np.ascontiguousarray(tangents, float).reshape(-1, 2)
    V = np.ascontiguousarray(inwards, float).reshape(-1, 2)
    w, P, Q = (np.ascontiguousarray(np.broadcast_to(np.asarray(a, float), (o.shape[0],)))
               for a in (half_widths, p0, q0))
    g = np.ascontiguousarray(group, np.int64)
    out = np.zeros((int(n_groups), p.shape[0], 3))
    if _backend(backend, "numba", "numpy") == "numpy":
        for c in range(o.shape[0]):
            out[g[c]] += strip_stress(p, o[c], T[c], V[c], w[c], P[c], Q[c])
    else:
        _strip_groups_loop(p, o, T, V, w, P, Q, g, out)
    return out
