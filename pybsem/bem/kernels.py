"""Kelvin fundamental solutions and their integrals over straight elements.

Notation (``docs/bem.md``, ``method.md`` section 3): source point ``p``, field point ``q``
on an element, ``r = q - p``, ``dr = r / |r|``, ``n`` the unit outward normal at ``q``,
``drdn = dr . n``. Plane strain; pass ``nu / (1 + nu)`` for plane stress.

    u*_ij = 1/(8 pi G (1-nu)) [ (3-4nu) ln(1/r) d_ij + dr_i dr_j ]
    t*_ij = -1/(4 pi (1-nu) r) { drdn [ (1-2nu) d_ij + 2 dr_i dr_j ]
                                 - (1-2nu) (dr_i n_j - dr_j n_i) }
    D_kij = 1/(4 pi (1-nu) r) { (1-2nu)(d_ki dr_j + d_kj dr_i - d_ij dr_k) + 2 dr_i dr_j dr_k }
    S_kij = G/(2 pi (1-nu) r^2) { 2 drdn [ (1-2nu) d_ij dr_k + nu (d_ik dr_j + d_jk dr_i)
                                           - 4 dr_i dr_j dr_k ]
                                  + 2 nu (n_i dr_j dr_k + n_j dr_i dr_k)
                                  + (1-2nu)(2 n_k dr_i dr_j + n_j d_ik + n_i d_jk)
                                  - (1-4nu) n_k d_ij }

Integration rule (identical in both back ends, so they agree to rounding): for a point at
distance ``D`` from an element of length ``L``,

- ``D >= 4 L``: one 6-point Gauss-Legendre panel;
- ``2 L <= D < 4 L``: one 8-point panel;
- ``D < 2 L``: graded panels from the closest point ``c`` of the element, breakpoints at
  ``c +- D * (0, 1, 2, 4, 8, ...)`` clipped to the element, 10 points each. Every panel
  is then no longer than its distance to ``p``, so the relative quadrature error of the
  ``1/r^2`` kernel stays near 1e-12 per panel whatever ``D / L`` (the number of panels
  grows like ``log2(L / D)``);
- ``D <= 1e-10 L`` (the point lies on the element): the pair is skipped (left zero) and
  reported in the returned mask: these singular terms are the assembler's job.

The densities multiplying t* and S are returned as moments ``xi^k``, k = 0, 1, 2,
``xi = s / L`` along the element from its start: any shape function up to quadratic is a
combination of them. u* and D multiply the traction, constant per element.

Two back ends compute the same integrals: ``*_numba`` (compiled loops, used by default)
and ``*_numpy`` (vectorised numpy over the points, with the kernels written in tensor
form independently of the scalar numba code). Tests compare them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "kelvin_u", "kelvin_t", "kernel_D", "kernel_S",
    "boundary_integrals", "interior_integrals",
    "boundary_integrals_numpy", "interior_integrals_numpy",
    "boundary_integrals_numba", "interior_integrals_numba",
    "STRESS_COMPONENTS",
]

#: (i, j) index pairs of the stress components in output order: xx, yy, xy
STRESS_COMPONENTS = ((0, 0), (1, 1), (0, 1))

FAR6 = 4.0      # D / L beyond which 6 Gauss points are used
FAR8 = 2.0      # D / L beyond which a single 8-point panel is used
ON_TOL = 1e-10  # D / L below which the point is on the element

_X6, _W6 = np.polynomial.legendre.leggauss(6)
_X8, _W8 = np.polynomial.legendre.leggauss(8)
_X10, _W10 = np.polynomial.legendre.leggauss(10)


# ---------------------------------------------------------------------------------------
# kernels, numpy (tensor form)
# ---------------------------------------------------------------------------------------
_I2 = np.eye(2)


def kelvin_u(r, nu, G):
    """u*_ij for separation vectors ``r = q - p`` of shape (..., 2): returns (..., 2, 2)."""
    r = np.asarray(r, float)
    rr = np.linalg.norm(r, axis=-1)
    dr = r / rr[..., None]
    c = 1.0 / (8 * math.pi * G * (1 - nu))
    return c * ((3 - 4 * nu) * np.log(1.0 / rr)[..., None, None] * _I2
                + dr[..., :, None] * dr[..., None, :])


def kelvin_t(r, n, nu):
    """t*_ij for ``r = q - p`` (..., 2) and outward normals ``n`` (..., 2): (..., 2, 2)."""
    r = np.asarray(r, float)
    rr = np.linalg.norm(r, axis=-1)
    dr = r / rr[..., None]
    n = np.broadcast_to(n, r.shape)
    drdn = (dr * n).sum(-1)[..., None, None]
    drn = dr[..., :, None] * n[..., None, :]
    return (-1.0 / (4 * math.pi * (1 - nu) * rr))[..., None, None] * (
        drdn * ((1 - 2 * nu) * _I2 + 2 * dr[..., :, None] * dr[..., None, :])
        - (1 - 2 * nu) * (drn - np.swapaxes(drn, -1, -2)))


def kernel_D(r, nu):
    """D_kij for ``r = q - p`` (..., 2): returns (..., 2, 2, 2) indexed [k, i, j]."""
    r = np.asarray(r, float)
    rr = np.linalg.norm(r, axis=-1)
    dr = r / rr[..., None]
    d = _I2
    t1 = (np.einsum("ki,...j->...kij", d, dr) + np.einsum("kj,...i->...kij", d, dr)
          - np.einsum("ij,...k->...kij", d, dr))
    t2 = np.einsum("...i,...j,...k->...kij", dr, dr, dr)
    return (1.0 / (4 * math.pi * (1 - nu) * rr))[..., None, None, None] * (
        (1 - 2 * nu) * t1 + 2 * t2)


def kernel_S(r, n, nu, G):
    """S_kij for ``r = q - p`` and normals ``n`` (..., 2): returns (..., 2, 2, 2) [k, i, j]."""
    r = np.asarray(r, float)
    rr = np.linalg.norm(r, axis=-1)
    dr = r / rr[..., None]
    n = np.broadcast_to(n, r.shape)
    d = _I2
    drdn = (dr * n).sum(-1)[..., None, None, None]
    a = ((1 - 2 * nu) * np.einsum("ij,...k->...kij", d, dr)
         + nu * (np.einsum("ik,...j->...kij", d, dr) + np.einsum("jk,...i->...kij", d, dr))
         - 4 * np.einsum("...i,...j,...k->...kij", dr, dr, dr))
    b = 2 * nu * (np.einsum("...i,...j,...k->...kij", n, dr, dr)
                  + np.einsum("...j,...i,...k->...kij", n, dr, dr))
    c = (1 - 2 * nu) * (2 * np.einsum("...k,...i,...j->...kij", n, dr, dr)
                        + np.einsum("...j,ik->...kij", n, d)
                        + np.einsum("...i,jk->...kij", n, d))
    e = (1 - 4 * nu) * np.einsum("...k,ij->...kij", n, d)
    return (G / (2 * math.pi * (1 - nu) * rr ** 2))[..., None, None, None] * (
        2 * drdn * a + b + c - e)


# ---------------------------------------------------------------------------------------
# quadrature points, numpy (same rule as the numba loops)
# ---------------------------------------------------------------------------------------
def _element_frame(points, start, tangent, normal, L):
    rel = points - start[None, :]
    s0 = rel @ tangent
    h = rel @ normal
    sc = np.clip(s0, 0.0, L)
    D = np.hypot(s0 - sc, h)
    return sc, D


def _quadrature_numpy(points, start, tangent, normal, L):
    """Quadrature nodes for one element and all points.

    Returns a list of groups ``(idx, s, w)``: point indices (g,), abscissae along the
    element (g, q) and weights (g, q), and the bool mask of skipped (on-element) points.
    """
    sc, D = _element_frame(points, start, tangent, normal, L)
    groups = []
    on = D <= ON_TOL * L
    far6 = D >= FAR6 * L
    far8 = (D >= FAR8 * L) & ~far6
    near = ~(far6 | far8 | on)
    for mask, x, w in ((far6, _X6, _W6), (far8, _X8, _W8)):
        idx = np.nonzero(mask)[0]
        if idx.size:
            s = np.broadcast_to(0.5 * L + 0.5 * L * x, (idx.size, x.size))
            ww = np.broadcast_to(0.5 * L * w, (idx.size, x.size))
            groups.append((idx, s, ww))
    idx = np.nonzero(near)[0]
    if idx.size:
        c, d = sc[idx], D[idx]
        side = np.maximum(L - c, c)
        K = int(np.max(np.ceil(np.log2(np.maximum(side / d, 1.0))))) + 2
        offs = np.concatenate([[0.0], 2.0 ** np.arange(K)])[None, :] * d[:, None]
        right = np.minimum(c[:, None] + offs, L)
        left = np.maximum(c[:, None] - offs, 0.0)
        a = np.concatenate([right[:, :-1], left[:, 1:]], axis=1)
        b = np.concatenate([right[:, 1:], left[:, :-1]], axis=1)
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        s = (mid[:, :, None] + half[:, :, None] * _X10[None, None, :]).reshape(idx.size, -1)
        ww = (half[:, :, None] * _W10[None, None, :]).reshape(idx.size, -1)
        groups.append((idx, s, ww))
    return groups, on


def boundary_integrals_numpy(points, starts, tangents, normals, lengths, nu, G):
    """Integrals of u* and t* over every element, numpy back end.

    Parameters
    ----------
    points : (m, 2) ndarray
        Source points p, m.
    starts, tangents, normals : (N, 2) ndarray
        Element start points (m), unit tangents, unit outward normals.
    lengths : (N,) ndarray
        Element lengths, m.
    nu, G : float
        Poisson's ratio (plane strain value) and shear modulus (Pa).

    Returns
    -------
    U : (2m, 2N) ndarray
        ``U[2a+i, 2e+j] = int_e u*_ij(p_a, q) ds`` (m / Pa).
    T : (3, 2m, 2N) ndarray
        Moments ``T[k] = int_e t*_ij(p_a, q) xi^k ds``, ``xi = s / L`` (dimensionless).
    on : (m, N) bool ndarray
        Pairs skipped because the point lies on the element.
    """
    points = np.ascontiguousarray(points, float)
    m, N = points.shape[0], starts.shape[0]
    U = np.zeros((m, 2, N, 2))
    T = np.zeros((3, m, 2, N, 2))
    on = np.zeros((m, N), bool)
    for e in range(N):
        L = lengths[e]
        groups, on[:, e] = _quadrature_numpy(points, starts[e], tangents[e], normals[e], L)
        for idx, s, w in groups:
            q = starts[e][None, None, :] + s[..., None] * tangents[e][None, None, :]
            r = q - points[idx][:, None, :]
            u = kelvin_u(r, nu, G)
            t = kelvin_t(r, normals[e], nu)
            xi = s / L
            U[idx, :, e, :] = np.einsum("gq,gqij->gij", w, u)
            for k in range(3):
                T[k][idx, :, e, :] = np.einsum("gq,gqij->gij", w * xi ** k, t)
    return (U.reshape(2 * m, 2 * N), T.reshape(3, 2 * m, 2 * N), on)


def interior_integrals_numpy(points, starts, tangents, normals, lengths, nu, G):
    """Integrals of D and S over every element, numpy back end.

    Returns
    -------
    Dm : (3m, 2N) ndarray
        ``Dm[3a+c, 2e+k] = int_e D_k(ij)(p_a, q) ds`` with ``(ij)`` the c-th of
        :data:`STRESS_COMPONENTS` (1/m * m = dimensionless per Pa of traction).
    S : (3, 3m, 2N) ndarray
        Moments ``S[k] = int_e S_k(ij)(p_a, q) xi^k ds`` (Pa/m).
    on : (m, N) bool ndarray
        Pairs skipped because the point lies on the element.
    """
    points = np.ascontiguousarray(points, float)
    m, N = points.shape[0], starts.shape[0]
    Dm = np.zeros((m, 3, N, 2))
    S = np.zeros((3, m, 3, N, 2))
    on = np.zeros((m, N), bool)
    ii = np.array([c[0] for c in STRESS_COMPONENTS])
    jj = np.array([c[1] for c in STRESS_COMPONENTS])
    for e in range(N):
        L = lengths[e]
        groups, on[:, e] = _quadrature_numpy(points, starts[e], tangents[e], normals[e], L)
        for idx, s, w in groups:
            q = starts[e][None, None, :] + s[..., None] * tangents[e][None, None, :]
            r = q - points[idx][:, None, :]
            Dk = kernel_D(r, nu)[..., ii, jj]          # (g, q, k, c)
            Sk = kernel_S(r, normals[e], nu, G)[..., ii, jj]
            xi = s / L
            Dm[idx, :, e, :] = np.einsum("gq,gqkc->gck", w, Dk)
            for k in range(3):
                S[k][idx, :, e, :] = np.einsum("gq,gqkc->gck", w * xi ** k, Sk)
    return (Dm.reshape(3 * m, 2 * N), S.reshape(3, 3 * m, 2 * N), on)


# ---------------------------------------------------------------------------------------
# numba back end
# ---------------------------------------------------------------------------------------
_njit = numba.njit(cache=True, fastmath=False)


@_njit
def _panel_bem(px, py, ax, ay, tx, ty, nx, ny, L, a, b, xg, wg, nu, G, out, row, col):
    # out: (U, T_0, T_1, T_2) stacked as out[4, 2m, 2N]
    cu = 1.0 / (8.0 * math.pi * G * (1.0 - nu))
    ct = -1.0 / (4.0 * math.pi * (1.0 - nu))
    k1 = 3.0 - 4.0 * nu
    k2 = 1.0 - 2.0 * nu
    mid = 0.5 * (a + b)
    half = 0.5 * (b - a)
    for g in range(xg.shape[0]):
        s = mid + half * xg[g]
        w = half * wg[g]
        rx = ax + s * tx - px
        ry = ay + s * ty - py
        r = math.sqrt(rx * rx + ry * ry)
        dx = rx / r
        dy = ry / r
        drdn = dx * nx + dy * ny
        lnr = -math.log(r)
        f = ct / r
        x1 = s / L
        x2 = x1 * x1
        u00 = cu * (k1 * lnr + dx * dx)
        u01 = cu * dx * dy
        u11 = cu * (k1 * lnr + dy * dy)
        t00 = f * (drdn * (k2 + 2.0 * dx * dx))
        t01 = f * (drdn * (2.0 * dx * dy) - k2 * (dx * ny - dy * nx))
        t10 = f * (drdn * (2.0 * dx * dy) - k2 * (dy * nx - dx * ny))
        t11 = f * (drdn * (k2 + 2.0 * dy * dy))
        out[0, row, col] += w * u00
        out[0, row, col + 1] += w * u01
        out[0, row + 1, col] += w * u01
        out[0, row + 1, col + 1] += w * u11
        for k in range(3):
            wp = w if k == 0 else (w * x1 if k == 1 else w * x2)
            out[1 + k, row, col] += wp * t00
            out[1 + k, row, col + 1] += wp * t01
            out[1 + k, row + 1, col] += wp * t10
            out[1 + k, row + 1, col + 1] += wp * t11


@_njit
def _ds_term(i, j, k, d0, d1, n0, n1, drdn, nu):
    dri = d0 if i == 0 else d1
    drj = d0 if j == 0 else d1
    drk = d0 if k == 0 else d1
    ni = n0 if i == 0 else n1
    nj = n0 if j == 0 else n1
    nk = n0 if k == 0 else n1
    dki = 1.0 if k == i else 0.0
    dkj = 1.0 if k == j else 0.0
    dij = 1.0 if i == j else 0.0
    dval = (1.0 - 2.0 * nu) * (dki * drj + dkj * dri - dij * drk) + 2.0 * dri * drj * drk
    sval = (2.0 * drdn * ((1.0 - 2.0 * nu) * dij * drk + nu * (dki * drj + dkj * dri)
                          - 4.0 * dri * drj * drk)
            + 2.0 * nu * (ni * drj * drk + nj * dri * drk)
            + (1.0 - 2.0 * nu) * (2.0 * nk * dri * drj + nj * dki + ni * dkj)
            - (1.0 - 4.0 * nu) * nk * dij)
    return dval, sval


@_njit
def _panel_int(px, py, ax, ay, tx, ty, nx, ny, L, a, b, xg, wg, nu, G, out, row, col):
    # out: (Dm, S_0, S_1, S_2) stacked as out[4, 3m, 2N]
    cd = 1.0 / (4.0 * math.pi * (1.0 - nu))
    cs = G / (2.0 * math.pi * (1.0 - nu))
    mid = 0.5 * (a + b)
    half = 0.5 * (b - a)
    for g in range(xg.shape[0]):
        s = mid + half * xg[g]
        w = half * wg[g]
        rx = ax + s * tx - px
        ry = ay + s * ty - py
        r = math.sqrt(rx * rx + ry * ry)
        dx = rx / r
        dy = ry / r
        drdn = dx * nx + dy * ny
        fd = w * cd / r
        fs = w * cs / (r * r)
        x1 = s / L
        x2 = x1 * x1
        for c in range(3):
            i = 0 if c == 0 else (1 if c == 1 else 0)
            j = 0 if c == 0 else 1
            for k in range(2):
                dval, sval = _ds_term(i, j, k, dx, dy, nx, ny, drdn, nu)
                out[0, row + c, col + k] += fd * dval
                out[1, row + c, col + k] += fs * sval
                out[2, row + c, col + k] += fs * x1 * sval
                out[3, row + c, col + k] += fs * x2 * sval


@_njit
def _panel(kind, px, py, ax, ay, tx, ty, nx, ny, L, a, b, xg, wg, nu, G, out, row, col):
    if kind == 0:
        _panel_bem(px, py, ax, ay, tx, ty, nx, ny, L, a, b, xg, wg, nu, G, out, row, col)
    else:
        _panel_int(px, py, ax, ay, tx, ty, nx, ny, L, a, b, xg, wg, nu, G, out, row, col)


@_njit
def _driver(kind, points, starts, tangents, normals, lengths, nu, G, x6, w6, x8, w8,
            x10, w10, out, on):
    nrow = 2 if kind == 0 else 3
    m = points.shape[0]
    N = starts.shape[0]
    for a_ in range(m):
        px = points[a_, 0]
        py = points[a_, 1]
        row = nrow * a_
        for e in range(N):
            ax = starts[e, 0]
            ay = starts[e, 1]
            tx = tangents[e, 0]
            ty = tangents[e, 1]
            nx = normals[e, 0]
            ny = normals[e, 1]
            L = lengths[e]
            relx = px - ax
            rely = py - ay
            s0 = relx * tx + rely * ty
            h = relx * nx + rely * ny
            sc = min(max(s0, 0.0), L)
            D = math.sqrt((s0 - sc) * (s0 - sc) + h * h)
            col = 2 * e
            if D <= ON_TOL * L:
                on[a_, e] = True
                continue
            if D >= FAR6 * L:
                _panel(kind, px, py, ax, ay, tx, ty, nx, ny, L, 0.0, L, x6, w6, nu, G,
                       out, row, col)
            elif D >= FAR8 * L:
                _panel(kind, px, py, ax, ay, tx, ty, nx, ny, L, 0.0, L, x8, w8, nu, G,
                       out, row, col)
            else:
                # graded panels right of the closest point c: [c + o_k, c + o_{k+1}]
                lo = 0.0
                o = D
                while sc + lo < L:
                    b = min(sc + o, L)
                    _panel(kind, px, py, ax, ay, tx, ty, nx, ny, L, sc + lo, b, x10, w10,
                           nu, G, out, row, col)
                    lo = o
                    o = 2.0 * o
                # and left of it
                lo = 0.0
                o = D
                while sc - lo > 0.0:
                    b = max(sc - o, 0.0)
                    _panel(kind, px, py, ax, ay, tx, ty, nx, ny, L, b, sc - lo, x10, w10,
                           nu, G, out, row, col)
                    lo = o
                    o = 2.0 * o



_DRIVER_CODE = {"bem": 0, "interior": 1}


def _run_numba(kind, points, starts, tangents, normals, lengths, nu, G):
    code, impl = _DRIVER_CODE[kind], _driver
    points = np.ascontiguousarray(points, float)
    m, N = points.shape[0], starts.shape[0]
    nrow = 2 if kind == "bem" else 3
    out = np.zeros((4, nrow * m, 2 * N))
    on = np.zeros((m, N), np.bool_)
    impl(code, points, np.ascontiguousarray(starts, float), np.ascontiguousarray(tangents, float),
         np.ascontiguousarray(normals, float), np.ascontiguousarray(lengths, float),
         float(nu), float(G), _X6, _W6, _X8, _W8, _X10, _W10, out, on)
    return out[0], out[1:], on


def boundary_integrals_numba(points, starts, tangents, normals, lengths, nu, G):
    """Numba twin of :func:`boundary_integrals_numpy` (same arguments and results)."""
    return _run_numba("bem", points, starts, tangents, normals, lengths, nu, G)


def interior_integrals_numba(points, starts, tangents, normals, lengths, nu, G):
    """Numba twin of :func:`interior_integrals_numpy` (same arguments and results)."""
    return _run_numba("interior", points, starts, tangents, normals, lengths, nu, G)


def boundary_integrals(points, starts, tangents, normals, lengths, nu, G, backend="numba"):
    """u* and t* element integrals with the chosen back end ("numba" or "numpy")."""
    if backend == "numba":
        return boundary_integrals_numba(points, starts, tangents, normals, lengths, nu, G)
    if backend == "numpy":
        return boundary_integrals_numpy(points, starts, tangents, normals, lengths, nu, G)
    raise ValueError(f"unknown backend {backend!r} (use 'numba' or 'numpy')")


def interior_integrals(points, starts, tangents, normals, lengths, nu, G, backend="numba"):
    """D and S element integrals with the chosen back end ("numba" or "numpy")."""
    if backend == "numba":
        return interior_integrals_numba(points, starts, tangents, normals, lengths, nu, G)
    if backend == "numpy":
        return interior_integrals_numpy(points, starts, tangents, normals, lengths, nu, G)
    raise ValueError(f"unknown backend {backend!r} (use 'numba' or 'numpy')")
