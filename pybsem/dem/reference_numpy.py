"""The numpy backend: the same contact model as :mod:`pybsem.dem.kernels`, written again.

Vectorised per particle pair (every vertex against every edge at once), the contact law
vectorised over all contacts, the history in a plain dict. Slow (a python loop over pairs
and steps) but short and independent of the numba code: ``tests/test_dem_twins.py`` holds
the two to 1e-12 relative. Same inputs/outputs as the numba functions (see kernels.py).
"""

from __future__ import annotations

import numpy as np

from .geometry import KIND_EDGE, KIND_VERTEX, KIND_WALL, closest_features
from .kernels import BAR_ID, PREFILTER, RULES_CONTINUOUS, RULES_V1


def global_vertices_np(pos, theta, shp, s_off, s_nv, s_verts):
    counts = s_nv[shp]
    owner = np.repeat(np.arange(pos.shape[0]), counts)
    local_rows = np.concatenate([np.arange(s_off[s], s_off[s] + s_nv[s]) for s in shp]) \
        if pos.shape[0] else np.zeros(0, np.int64)
    lx, ly = s_verts[local_rows, 0], s_verts[local_rows, 1]
    c, s = np.cos(theta)[owner], np.sin(theta)[owner]
    return np.column_stack([pos[owner, 0] + (c * lx - s * ly), pos[owner, 1] + (s * lx + c * ly)])


class ContactError(RuntimeError):
    """An extreme state of contact-model.md section 6 that stops the run. ``code``: 1 a vertex
    inside another particle's core, 2 on it, 3 the centre of disk ``i`` inside disk ``j``,
    4 the centre of particle ``i`` past a wall or the bar (``vertex`` = the wall id, ``j`` =
    -wall id), 5 the per-step displacement of particle ``i`` too large (``vertex`` = ``j`` =
    -1). ``i``, ``j`` are particle indices in the kernels, ids in what Scene raises."""

    def __init__(self, code, vertex, i, j, message=None):
        self.code, self.vertex, self.i, self.j = int(code), int(vertex), int(i), int(j)
        super().__init__(message or f"contact error {code}: vertex {vertex} of particle index "
                         f"{i} inside the core of particle index {j}")


def _direction(X, V, a1, a2, i, j):
    """Contacts of the vertices X of particle i against the core V of particle j."""
    r = closest_features(X, V)
    if np.any(r["inside"]):
        raise ContactError(1, int(np.argmax(r["inside"])), i, j)
    d = np.sqrt(r["d2"])
    if np.any(d == 0.0):
        raise ContactError(2, int(np.argmax(d == 0.0)), i, j)
    delta = a1 + a2 - d
    u = (r["y"] - X) / d[:, None]
    h = a1 - 0.5 * delta
    p = X + h[:, None] * u
    return r, delta, p, -u


def detect_np(pos, ids, shp, s_nv, s_a, s_rb, gv, p_off, walls, bar, rules):
    """Returns a list of contact tuples (i, j, v, kind, f, px, py, nx, ny, delta)."""
    order = np.argsort(ids, kind="stable")
    out = []
    n = pos.shape[0]
    for a in range(n):
        i = order[a]
        ni, ai = s_nv[shp[i]], s_a[shp[i]]
        Xi = gv[p_off[i]:p_off[i] + ni]
        for b in range(a + 1, n):
            j = order[b]
            nj, aj = s_nv[shp[j]], s_a[shp[j]]
            dx, dy = pos[j] - pos[i]
            rr = (s_rb[shp[i]] + s_rb[shp[j]]) * PREFILTER
            if dx * dx + dy * dy >= rr * rr:
                continue
            Xj = gv[p_off[j]:p_off[j] + nj]
            if rules == RULES_CONTINUOUS:
                do_pq, do_qp = (True, False) if ni == 1 else ((False, True) if nj == 1 else (True, True))
            else:
                do_pq = do_qp = True
            pq_vertex_of = {}
            if do_pq:
                r, delta, p, N = _direction(Xi, Xj, ai, aj, i, j)
                if ni == 1 and nj == 1 and delta[0] > min(ai, aj):
                    # contact-model.md 6: the smaller disk's centre (equal radii: P's) is inside
                    raise ContactError(3, 0, *((j, i) if aj < ai else (i, j)))
                for v in range(ni):
                    if r["kind"][v] == KIND_VERTEX:
                        pq_vertex_of[v] = int(r["index"][v])
                    if delta[v] > 0.0:
                        out.append((i, j, v, int(r["kind"][v]), int(r["index"][v]),
                                    p[v, 0], p[v, 1], N[v, 0], N[v, 1], delta[v]))
            if do_qp:
                r, delta, p, N = _direction(Xj, Xi, aj, ai, j, i)
                for w in range(nj):
                    kind, idx = int(r["kind"][w]), int(r["index"][w])
                    if rules == RULES_V1 and kind == KIND_VERTEX and pq_vertex_of.get(idx) == w:
                        continue
                    if delta[w] > 0.0:
                        out.append((j, i, w, kind, idx, p[w, 0], p[w, 1], N[w, 0], N[w, 1], delta[w]))
    lines = list(walls)
    if bar is not None:
        lines.append((BAR_ID, 1, bar[1], -1.0))
    for a in range(n):
        i = order[a]
        ni, ai = s_nv[shp[i]], s_a[shp[i]]
        X = gv[p_off[i]:p_off[i] + ni]
        for wid, axis, c, side in lines:
            if not side * (pos[i, axis] - c) > 0.0:
                raise ContactError(4, wid, i, -wid)  # contact-model.md 6: the centre went through
        for v in range(ni):
            for wid, axis, c, side in lines:
                d = side * (X[v, axis] - c)
                delta = ai - d
                if delta > 0.0:
                    nvec = np.zeros(2)
                    nvec[axis] = side
                    h = ai - 0.5 * delta
                    out.append((i, -wid, v, KIND_WALL, -1, X[v, 0] - h * nvec[0],
                                X[v, 1] - h * nvec[1], nvec[0], nvec[1], delta))
    return out


def _key(i, j, v, kind, f, n, rules):
    if rules == RULES_V1 and kind != KIND_WALL:
        code = v * 65536 + (f if kind == KIND_EDGE else 32768 + f)
    else:
        code = v
    return ((i * (n + 8) + (j + 8)) << 31) + code


def evaluate_np(pos, theta, vel, omega, mass, ids, shp, s_off, s_nv, s_verts, s_a, s_rb, p_off,
                walls, bar, params, rules, update, history):
    """One force evaluation. ``walls`` a list of (wall id, axis, position, side); ``bar``
    the bar state array (8,) or None; ``history`` a dict key -> xi (not modified).

    Returns (ci, cf, force, torque, reaction, new_history, stats)."""
    kn, kt, mu, zeta, _alpha, dt, _gamma = params[:7]
    n = pos.shape[0]
    gv = global_vertices_np(pos, theta, shp, s_off, s_nv, s_verts)
    rows = detect_np(pos, ids, shp, s_nv, s_a, s_rb, gv, p_off, walls, bar, rules)
    nc = len(rows)
    ci = np.zeros((nc, 6), np.int64)
    cf = np.zeros((nc, 10))
    for c, row in enumerate(rows):
        ci[c, :5] = row[:5]
        cf[c, :5] = row[5:]
    i, j, kind = ci[:, 0], ci[:, 1], ci[:, 3]
    wall = kind == KIND_WALL
    jj = np.where(wall, 0, j)
    p, N, delta = cf[:, 0:2], cf[:, 2:4], cf[:, 4]
    T = np.column_stack([-N[:, 1], N[:, 0]])
    r1 = p - pos[i]
    r2 = np.where(wall[:, None], 0.0, p - pos[jj])
    v1 = vel[i] + omega[i][:, None] * np.column_stack([-r1[:, 1], r1[:, 0]])
    v2 = vel[jj] + omega[jj][:, None] * np.column_stack([-r2[:, 1], r2[:, 0]])
    vbar = bar[2] if bar is not None else 0.0
    v2 = np.where(wall[:, None], np.where((j == -BAR_ID)[:, None], np.array([0.0, vbar]), 0.0), v2)
    meff = np.where(wall, mass[i], mass[i] * mass[jj] / (mass[i] + mass[jj]))
    vrel = v1 - v2
    vn = vrel[:, 0] * N[:, 0] + vrel[:, 1] * N[:, 1]
    vt = vrel[:, 0] * T[:, 0] + vrel[:, 1] * T[:, 1]
    fn = np.maximum(kn * delta - 2.0 * zeta * np.sqrt(kn * meff) * vn, 0.0)
    keys = np.array([_key(int(a), int(b), int(v), int(k), int(f), n, rules)
                     for a, b, v, k, f in ci[:, :5]], dtype=np.int64)
    ci[:, 5] = keys
    new_history = {}
    if mu > 0.0 and kt > 0.0:
        xi = np.array([history.get(int(k), 0.0) for k in keys], dtype=np.float64)
        if update:
            xi = xi + vt * dt
        ft = -kt * xi
        lim = mu * kn * delta
        slip = np.abs(ft) > lim
        xi = np.where(slip, np.sign(xi) * lim / kt, xi)
        ft = np.where(slip, -kt * xi, ft)
        new_history = {int(k): float(x) for k, x in zip(keys, xi)}
    else:
        xi = np.zeros(nc)
        ft = np.zeros(nc)
    F = fn[:, None] * N + ft[:, None] * T
    cf[:, 5], cf[:, 6], cf[:, 7], cf[:, 8], cf[:, 9] = xi, fn, ft, F[:, 0], F[:, 1]
    # accumulate in the numba kernel's order (contact by contact, first body then second) so
    # that nearly balanced sums agree to the last bit, not only to round-off of the terms
    tq1 = r1[:, 0] * F[:, 1] - r1[:, 1] * F[:, 0]
    tq2 = r2[:, 0] * (-F[:, 1]) - r2[:, 1] * (-F[:, 0])
    idx = np.column_stack([i, jj]).ravel()
    keep = np.column_stack([np.ones(nc, bool), ~wall]).ravel()
    fv = np.stack([F, -F], axis=1).reshape(-1, 2)
    tv = np.column_stack([tq1, tq2]).ravel()
    force = np.zeros((n, 2))
    torque = np.zeros(n)
    np.add.at(force, idx[keep], fv[keep])
    np.add.at(torque, idx[keep], tv[keep])
    on_bar = j == -BAR_ID
    reaction = float(np.cumsum(-F[on_bar, 1])[-1]) if on_bar.any() else 0.0
    amin = np.where(wall, s_a[shp[i]], np.minimum(s_a[shp[i]], s_a[shp[jj]]))
    big = delta > amin
    stats = (int(big.sum()), float((delta / amin)[big].max()) if big.any() else 0.0)
    return ci, cf, force, torque, reaction, new_history, stats


def displacement_check_np(vel, omega, rb, dt, a_min, w_min, disp, done):
    """contact-model.md 6 after the drift (the numba ``displacement_check_nb`` again): s_max =
    max_i (|v_i| + |omega_i| r_i) dt, NaN as inf; fills disp[0:6] (the run's first
    warning) or disp[6:12] and raises ContactError(5, -1, i, -1) on the error."""
    if vel.shape[0] == 0:
        return
    speed = np.sqrt(vel[:, 0] * vel[:, 0] + vel[:, 1] * vel[:, 1])
    s = (speed + np.abs(omega) * rb) * dt
    s = np.where(np.isnan(s), np.inf, s)
    i = int(np.argmax(s))
    s2 = 2.0 * s[i]
    if s2 > 0.5 * w_min:
        k = 6
    elif s2 > 0.5 * a_min and disp[0] == 0.0:
        k = 0
    else:
        return
    disp[k:k + 6] = [1.0, done, i, speed[i], abs(omega[i]), s[i]]
    if k == 6:
        raise ContactError(5, -1, i, -1)


def damped(f, v, alpha, gamma=0.0, m=None):
    """Cundall's local damping D(f, v) = f - alpha |f| sign(v) (contact-model.md section 5), then
    the optional viscous term - gamma m v (docs/reference-dem.md; 0 in contact model v1)."""
    out = f - alpha * np.abs(f) * np.sign(v)
    if gamma != 0.0:
        out = out - gamma * m * v
    return out
