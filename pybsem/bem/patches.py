"""Hertz / Mindlin contact patches of the ``hertz`` load model, for many contacts at once.

A contact with a compressive normal load ``P`` (per unit thickness) is one or two elliptic
strips on its element's line (:func:`pybsem.bem.loads.hertz_strips`): full slip one strip
``(b, p0, Q p0 / P)``, partial slip ``(b, p0, mu p0 sign Q)`` and ``(c, 0, -mu p0 (c/b)
sign Q)``, with

    b = sqrt(4 P R* / (pi E*)),  p0 = 2 P / (pi b),  c = b sqrt(1 - |Q| / (mu P)).

The remainder load of a strip ``(w, p0, q0)`` centred at ``O`` on the line of element
``e`` (unit tangent ``tau``, outward normal ``n``, traction vector ``g = -p0 n + q0 tau``)
on every element ``j`` is (:func:`pybsem.bem.loads.strip_element_forces`)

    F_j = sum_q  -int_j sigma_F(O + s_q tau; wt_q g) . n ds  +  share_j g
    M_j = [sum_q (first Legendre moments)  +  (2/L_j) (first_j - (s0_j + L_j/2) share_j) g]
          * lw_j
    share_j = w [E(s1/w) - E(s0/w)],  first_j = w^2 [M(s1/w) - M(s0/w)]
    E(u) = (u sqrt(1-u^2) + asin u) / 2,  M(u) = (1 - (1-u^2)^1.5) / 3

``(s_q, wt_q)`` the patch quadrature (Gauss-Legendre in ``phi``, ``s = w sin phi``, split
where the straight run through element ``e`` ends), ``s0_j, s1_j`` the arc length of
element ``j``'s ends from ``O``, ``lw_j`` the linear weights
(:func:`pybsem.bem.loads.linear_weights`); ``F_j = M_j = 0`` on elements collinear with
``e``. On elements at least ``FAR_PATCH`` half-widths from the patch the smooth integrand
is integrated with a few Gauss-Chebyshev nodes instead (``FAR_NODES``; the same element
forces to rounding). Here these are computed for every strip of every particle in one call:
``*_numba`` (one compiled loop over strips, elements and quadrature nodes) and
``*_numpy`` (the per-strip vectorised code, the reference); they agree to rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import _backend

__all__ = ["hertz_strip_arrays", "strip_element_forces_many"]

_njit = numba.njit(cache=True, fastmath=False)
_TWO_PI = 2.0 / math.pi
#: elements on either side of the loaded one whose ends split the patch quadrature
_NEAR = 3
#: elements at least FAR_PATCH[i] half-widths from a patch's centre take the patch with
#: FAR_NODES[i] Gauss-Chebyshev nodes of the second kind (``int_-1^1 sqrt(1-u^2) f(u) du
#: = sum_i pi/(n+1) sin^2 t_i f(cos t_i)``, ``t_i = i pi/(n+1)``, error ~ (w / 2r)^(2n)):
#: the same element forces as the full quadrature to 1e-15 of the largest (measured)
FAR_PATCH, FAR_NODES = (8.0, 32.0, 128.0), (6, 4, 3)


def _chebyshev2(n, width):
    """Nodes ``cos t_i`` and weights ``pi/(n+1) sin^2 t_i`` of the n-point rule, padded
    with zeros to ``width``."""
    t = np.arange(1, n + 1) * math.pi / (n + 1)
    u, w = np.zeros(width), np.zeros(width)
    u[:n], w[:n] = np.cos(t), math.pi / (n + 1) * np.sin(t) ** 2
    return u, w


#: the far rules' nodes and weights, one row per rule (zero-padded)
_UF, _WF = (np.array(v) for v in zip(*(_chebyshev2(n, max(FAR_NODES)) for n in FAR_NODES)))


def hertz_strip_arrays(P, Q, R_star, E_star, mu):
    """:func:`pybsem.bem.loads.hertz_strips` of many contacts (module docstring).

    Returns ``(contact, w, p0, q0)`` arrays, one row per strip, contact-major (a contact's
    full strip before its stick-zone strip), and the mask of the contacts without a
    compressive normal load (they stay point forces)."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    R = np.broadcast_to(np.asarray(R_star, float), P.shape)
    ok = P > 0
    idx = np.nonzero(ok)[0]
    Pk, Qk = P[idx], Q[idx]
    b = np.sqrt(4.0 * Pk * R[idx] / (math.pi * E_star))
    p0 = 2.0 * Pk / (math.pi * b)
    part = (Qk != 0) & (mu > 0) & (np.abs(Qk) < mu * Pk)      # partial slip: two strips
    sg = np.copysign(1.0, Qk)
    first = np.cumsum(1 + part) - (1 + part)                  # row of each full strip
    rows = np.repeat(idx, 1 + part)
    w, pp, qq = (np.zeros(rows.size) for _ in range(3))
    w[first], pp[first] = b, p0
    qq[first] = np.where(part, mu * p0 * sg, Qk * p0 / Pk)
    if np.any(part):
        c = b[part] * np.sqrt(1.0 - np.abs(Qk[part]) / (mu * Pk[part]))
        w[first[part] + 1] = c
        qq[first[part] + 1] = -mu * p0[part] * (c / b[part]) * sg[part]
    return rows, w, pp, qq, ~ok


# ---------------------------------------------------------------------------------------
# numpy twin: the per-strip code
# ---------------------------------------------------------------------------------------
def strip_element_forces_many_numpy(boundary, origins, elements, w, p0, q0, group,
                                    n_groups):
    """Remainder element forces and first moments (n_groups, N, 2) of strips summed by
    ``group``: :func:`pybsem.bem.loads.strip_element_forces` of each."""
    from .loads import strip_element_forces
    N = boundary.n_elements
    out, mom = np.zeros((int(n_groups), N, 2)), np.zeros((int(n_groups), N, 2))
    for c in range(len(elements)):
        f1, m1 = strip_element_forces(boundary, origins[c], int(elements[c]), float(w[c]),
                                      float(p0[c]), float(q0[c]))
        out[group[c]] += f1
        mom[group[c]] += m1
    return out, mom


# ---------------------------------------------------------------------------------------
# numba twin
# ---------------------------------------------------------------------------------------
@_njit
def _strip_quadrature(w, breaks, XG, WG):
    """Nodes ``s`` and weights of ``int_-w^w g(s) sqrt(1 - s^2/w^2) ds``: Gauss-Legendre
    in ``phi`` (``s = w sin phi``, ``ds sqrt(1 - s^2/w^2) = w cos^2 phi dphi``) on the
    sub-intervals between the distinct ``-w, w`` and ``breaks`` clipped to ``[-w, w]``
    (sub-intervals shorter than 1e-15 in phi are skipped)."""
    br = np.empty(breaks.size + 2)
    br[0], br[1] = -w, w
    for i in range(breaks.size):
        br[i + 2] = min(max(breaks[i], -w), w)
    br = np.unique(br)
    ph = np.arcsin(np.minimum(np.maximum(br / w, -1.0), 1.0))
    q = XG.size
    s, wt = np.empty(q * (ph.size - 1)), np.empty(q * (ph.size - 1))
    k = 0
    for i in range(ph.size - 1):
        a, c = ph[i], ph[i + 1]
        if c - a <= 1e-15:
            continue
        for j in range(q):
            phi = 0.5 * (a + c) + 0.5 * (c - a) * XG[j]
            s[k] = w * math.sin(phi)
            wt[k] = 0.5 * (c - a) * WG[j] * w * math.cos(phi) ** 2
            k += 1
    return s[:k], wt[:k]


@_njit
def _half_ellipse(u):
    """``E(u) = int_0^u sqrt(1-v^2) dv`` and ``M(u) = int_0^u v sqrt(1-v^2) dv``, u
    clipped to [-1, 1]."""
    u = min(max(u, -1.0), 1.0)
    return 0.5 * (u * math.sqrt(1.0 - u * u) + math.asin(u)), \
        (1.0 - (1.0 - u * u) ** 1.5) / 3.0


@_njit
def _segment_distance(ox, oy, ax, ay, tx, ty, L):
    """Distance from ``o`` to the element from ``a`` along unit ``t``, length ``L``."""
    rx, ry = ox - ax, oy - ay
    s = min(max(rx * tx + ry * ty, 0.0), L)
    qx, qy = rx - s * tx, ry - s * ty
    return math.sqrt(qx * qx + qy * qy)


@_njit
def _linear_weight(dist, L):
    """Weight of the remainder's linear part on an element of length ``L`` at ``dist``
    from the source: ``x^2 (3 - 2x)``, ``x = clip((dist / L - 0.1) / 0.2, 0, 1)``
    (:func:`pybsem.bem.loads.linear_weights`, reach 0)."""
    x = min(max((dist / L - 0.1) / (0.3 - 0.1), 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@_njit
def _flamant_on_element(ax, ay, tx, ty, nx, ny, L, c, ox, oy, fx, fy, tol, acc):
    """Adds ``-int sigma . n ds`` and its first Legendre moment of a point force ``f`` at
    ``o`` on a straight element (start ``a``, tangent ``t``, normal ``n``, length ``L``,
    ``c = 2 / L``) to ``acc`` (fx, fy, mx, my): the J0-J3 of
    :func:`pybsem.bem.halfplane.flamant_element_forces_numpy` with one angle and one
    logarithm per element, ``theta_b - theta_a = atan2(d L, d^2 + u_a u_b)`` (the angle
    between ``(d, u_a)`` and ``(d, u_b)``, either sign of ``d``) and ``ln r_b^2 - ln r_a^2
    = ln(r_b^2 / r_a^2)``."""
    rx, ry = ax - ox, ay - oy
    d = rx * nx + ry * ny
    if abs(d) <= tol * L:
        return
    ua = rx * tx + ry * ty
    ub = ua + L
    rb2 = d * d + ub * ub
    ia = 1.0 / (d * d + ua * ua)
    ib = 1.0 / rb2
    dth = math.atan2(d * L, d * d + ua * ub)
    ddu = d * (ub * ib - ua * ia)
    j0, j1, j2 = 0.5 * (ddu + dth), -0.5 * d * d * (ib - ia), 0.5 * (dth - ddu)
    j3 = 0.5 * d * (math.log(rb2 * ia) + d * d * (ib - ia))
    fn, ft = fx * nx + fy * ny, fx * tx + fy * ty
    um = ua + 0.5 * L
    fe = _TWO_PI * (fn * j0 * nx + j1 * (fn * tx + ft * nx) + ft * j2 * tx)
    mu = _TWO_PI * (fn * d * j1 * nx + d * j2 * (fn * tx + ft * nx) + ft * j3 * tx)
    acc[0] += fe
    acc[2] += c * (mu - um * fe)
    fe = _TWO_PI * (fn * j0 * ny + j1 * (fn * ty + ft * ny) + ft * j2 * ty)
    mu = _TWO_PI * (fn * d * j1 * ny + d * j2 * (fn * ty + ft * ny) + ft * j3 * ty)
    acc[1] += fe
    acc[3] += c * (mu - um * fe)


@_njit
def _strip_on_element(j, e, ox, oy, gx, gy, s, wt, nq, A, T, Nrm, L, acc):
    """Adds to ``acc`` (fx, fy, mx, my) the Flamant sum of one strip's first ``nq``
    quadrature nodes ``s``, weights ``wt`` (loads ``wt g``) on element ``j``; nothing if
    ``j`` is collinear with the loaded element ``e`` (module docstring)."""
    nx, ny = Nrm[e, 0], Nrm[e, 1]
    if abs((A[j, 0] - ox) * nx + (A[j, 1] - oy) * ny) <= 1e-12 * L[j] and \
            Nrm[j, 0] * nx + Nrm[j, 1] * ny > 1.0 - 1e-12:
        return False
    tx, ty, c = T[e, 0], T[e, 1], 2.0 / L[j]
    for q in range(nq):
        _flamant_on_element(A[j, 0], A[j, 1], T[j, 0], T[j, 1], Nrm[j, 0], Nrm[j, 1], L[j],
                            c, ox + s[q] * tx, oy + s[q] * ty, wt[q] * gx, wt[q] * gy,
                            1e-12, acc)
    return True


@_njit
def _patch_share(s0, L, w, gx, gy, acc):
    """Adds the patch mapped by arc length on an element from ``s0`` to ``s0 + L``:
    ``share g`` and its first moment (module docstring); nothing without overlap."""
    if s0 >= w or s0 + L <= -w:
        return
    e1, m1 = _half_ellipse((s0 + L) / w)
    e0, m0 = _half_ellipse(s0 / w)
    share = w * (e1 - e0)
    c = (2.0 / L) * (w * w * (m1 - m0) - (s0 + 0.5 * L) * share)
    acc[0] += share * gx
    acc[1] += share * gy
    acc[2] += c * gx
    acc[3] += c * gy


@_njit
def _strips_loop(A, B, T, Nrm, L, S, o, el, w, p0, q0, group, XG, WG, UF, WF, nf, far,
                 out, mom):
    N, Ltot = A.shape[0], S[-1]
    acc = np.zeros(4)
    breaks = np.empty(2 * (2 * _NEAR + 1))
    for c in range(o.shape[0]):
        e, g, ox, oy, wc = el[c], group[c], o[c, 0], o[c, 1], w[c]
        tx, ty, nx, ny = T[e, 0], T[e, 1], Nrm[e, 0], Nrm[e, 1]
        for i in range(2 * _NEAR + 1):
            k = (e - _NEAR + i) % N
            breaks[i] = (A[k, 0] - ox) * tx + (A[k, 1] - oy) * ty
            breaks[2 * _NEAR + 1 + i] = (B[k, 0] - ox) * tx + (B[k, 1] - oy) * ty
        s, wt = _strip_quadrature(wc, breaks, XG, WG)
        sf, wf = wc * UF, wc * WF
        gx, gy = -p0[c] * nx + q0[c] * tx, -p0[c] * ny + q0[c] * ty
        so = S[e] + ((ox - A[e, 0]) * tx + (oy - A[e, 1]) * ty)
        for j in range(N):
            acc[:] = 0.0
            dist = _segment_distance(ox, oy, A[j, 0], A[j, 1], T[j, 0], T[j, 1], L[j])
            i = far.size - 1
            while i >= 0 and dist < far[i] * wc:
                i -= 1
            if i >= 0:                  # a far rule
                _strip_on_element(j, e, ox, oy, gx, gy, sf[i], wf[i], nf[i], A, T, Nrm, L,
                                  acc)
            elif _strip_on_element(j, e, ox, oy, gx, gy, s, wt, s.size, A, T, Nrm, L,
                                   acc) and dist < wc:    # only then can it overlap the patch
                s0 = (S[j] - so + 0.5 * Ltot) % Ltot - 0.5 * Ltot
                _patch_share(s0, L[j], wc, gx, gy, acc)
            lw = _linear_weight(dist, L[j])
            out[g, j, 0] += acc[0]
            out[g, j, 1] += acc[1]
            mom[g, j, 0] += acc[2] * lw
            mom[g, j, 1] += acc[3] * lw


def strip_element_forces_many_numba(boundary, origins, elements, w, p0, q0, group,
                                    n_groups):
    """Numba twin of :func:`strip_element_forces_many_numpy`."""
    from .loads import _WG, _XG
    b = boundary
    out, mom = np.zeros((int(n_groups), b.n_elements, 2)), np.zeros((int(n_groups),
                                                                      b.n_elements, 2))
    S = np.concatenate([[0.0], np.cumsum(b.lengths)])
    c = np.ascontiguousarray
    _strips_loop(c(b.starts, float), c(b.ends, float), c(b.tangents, float),
                 c(b.normals, float), c(b.lengths, float), S,
                 c(origins, float).reshape(-1, 2), c(elements, np.int64), c(w, float),
                 c(p0, float), c(q0, float), c(group, np.int64), _XG, _WG, _UF, _WF,
                 np.array(FAR_NODES, np.int64), np.array(FAR_PATCH), out, mom)
    return out, mom


def strip_element_forces_many(boundary, origins, elements, w, p0, q0, group, n_groups,
                              backend="numba"):
    """Remainder element forces and first moments (n_groups, N, 2) of elliptic strips
    (module docstring), summed by ``group``."""
    return _backend(backend, strip_element_forces_many_numba,
                    strip_element_forces_many_numpy)(boundary, origins, elements, w, p0,
                                                     q0, group, n_groups)
