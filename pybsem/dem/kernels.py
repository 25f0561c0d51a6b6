"""The numba backend: contact detection, contact law and the velocity-Verlet loop.

Everything a step needs runs compiled (``run_steps``), so a few 1e5 steps of tens of
particles take seconds. :mod:`pybsem.dem.reference_numpy` is the independent numpy twin;
``tests/test_dem_twins.py`` holds them to 1e-12.

Data layout (built by :class:`pybsem.dem.scene.Scene`):

- particles (N): ``pos`` (N, 2), ``theta``, ``vel`` (N, 2), ``omega``, ``mass``,
  ``inertia``, ``ids`` (int64), ``order`` (indices sorted by id), ``shp`` (0-based shape);
- shapes (S): ``s_off``, ``s_nv``, ``s_verts`` (sum nv, 2), ``s_a`` (sphero-radius),
  ``s_rb`` (bounding radius); ``p_off`` (N) is each particle's first row in ``gv`` (global
  vertices, recomputed at every evaluation);
- walls (W): ``w_id`` (1 xlo, 2 xhi, 3 ylo, 4 yhi), ``w_axis`` (0 x, 1 y), ``w_pos``,
  ``w_side`` (+1: particles on the side of larger coordinate);
- ``bar`` (8,): present, y, v, mass, applied force, damping, total force, reaction;
- ``params`` (9,): kn, kt, mu, damp_normal, damp_local, dt, damp_viscous, a_min, w_min; ``rules`` 0 = contact model v1
  literally, 1 = "continuous" (see docs/reference-dem.md); ``update`` 1 to add v_t dt to xi;
- history: ``h_keys`` (sorted int64), ``h_xi``;
- contacts: ``ci`` (cap, 6) int64 = first index, second index or -wall id, vertex, kind,
  feature index, key; ``cf`` (cap, 10) float64 = px, py, nx, ny, delta, xi, fn, ft, fx, fy
  (the force on the first body; N points from the second body to the first);
- ``err`` (4,) int64: code (0 ok, 1 vertex inside a core, 2 vertex on a core, 3 the
  centre of disk [2] inside disk [3], 4 the centre of particle [2] past wall [1] (its id),
  5 the per-step displacement of particle [2] too large), vertex (code 4: the wall id),
  particle index, other particle index (code 4: -wall id); ``stats`` (2,): number of
  evaluations of a contact with delta > min(a_1, a_2), largest delta / min(a);
- ``disp`` (12,): the per-step displacement check of contact-model.md section 6 (``params[7]`` =
  a_min, ``params[8]`` = w_min): [0:6] the run's first warning (flag, steps done before
  it, particle index, |v|, |omega|, s), [6:12] the same for the error.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import KIND_EDGE, KIND_VERTEX, KIND_WALL, closest_feature_nb

RULES_V1 = 0
RULES_CONTINUOUS = 1
BAR_ID = 5
PREFILTER = 1.0 + 1e-6  # bounding-circle test margin (contacts need a strictly smaller distance)


@njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def _push(ci, cf, nc, i, j, v, kind, f, px, py, nx, ny, delta):
    if nc >= ci.shape[0]:
        ci2 = np.zeros((2 * ci.shape[0] + 16, 6), np.int64)
        cf2 = np.zeros((2 * ci.shape[0] + 16, 10), np.float64)
        ci2[:nc] = ci[:nc]
        cf2[:nc] = cf[:nc]
        ci = ci2
        cf = cf2
    ci[nc, 0] = i
    ci[nc, 1] = j
    ci[nc, 2] = v
    ci[nc, 3] = kind
    ci[nc, 4] = f
    ci[nc, 5] = 0
    cf[nc, 0] = px
    cf[nc, 1] = py
    cf[nc, 2] = nx
    cf[nc, 3] = ny
    cf[nc, 4] = delta
    for k in range(5, 10):
        cf[nc, k] = 0.0
    return ci, cf, nc + 1


@njit(cache=True)
def global_vertices_nb(pos, theta, shp, s_off, s_nv, s_verts, p_off, gv):
    for i in range(pos.shape[0]):
        c = math.cos(theta[i])
        s = math.sin(theta[i])
        o = s_off[shp[i]]
        q = p_off[i]
        for k in range(s_nv[shp[i]]):
            lx = s_verts[o + k, 0]
            ly = s_verts[o + k, 1]
            gv[q + k, 0] = pos[i, 0] + (c * lx - s * ly)
            gv[q + k, 1] = pos[i, 1] + (s * lx + c * ly)


@njit(cache=True)
def contact_key(i, j, v, kind, f, n_particles, rules):
    """History key: ((first * (N + 8) + second + 8) << 31) + code, second = -wall id for walls.

    code = v (rules continuous, and walls always); contact model v1 particle-particle:
    v * 65536 + (edge e: e, vertex w: 32768 + w)."""
    code = v
    if rules == RULES_V1 and kind != KIND_WALL:
        if kind == KIND_EDGE:
            code = v * 65536 + f
        else:
            code = v * 65536 + 32768 + f
    return ((i * (n_particles + 8) + (j + 8)) << 31) + code


@njit(cache=True)
def _vertices_on_core(first, second, o1, n1, o2, n2, a1, a2, gv, rules, pq, fk, fi, ci, cf, nc,
                      err):
    """One direction of the pair search (contact-model.md 2): the vertices X of ``first`` (rows o1..
    o1 + n1 of gv) against the core of ``second``; a contact where delta = a1 + a2 - |Y - X|
    > 0, at X + (a1 - delta / 2) u with u = (Y - X) / |Y - X|, normal -u. P -> Q (``pq``)
    records each vertex's closest feature in fk, fi; Q -> P (rules v1) skips the
    vertex-vertex pairs that P -> Q found. Returns (ci, cf, nc, ok); not ok: err is set
    (contact-model.md 6: 1 a vertex inside the core, 2 on it, 3 a disk's centre inside a disk)."""
    for v in range(n1):
        xx = gv[o1 + v, 0]
        xy = gv[o1 + v, 1]
        yx, yy, d2, kind, idx, inside, cr = closest_feature_nb(xx, xy, gv, o2, n2)
        if pq:
            fk[v] = kind
            fi[v] = idx
        d = math.sqrt(d2)
        if inside or d == 0.0:
            err[0] = 1 if inside else 2
            err[1] = v
            err[2] = first
            err[3] = second
            return ci, cf, nc, False
        if (not pq and rules == RULES_V1 and kind == KIND_VERTEX and fk[idx] == KIND_VERTEX
                and fi[idx] == v):
            continue  # the vertex-vertex pair (idx, v) was counted P -> Q
        delta = a1 + a2 - d
        if n1 == 1 and n2 == 1 and delta > min(a1, a2):
            # contact-model.md 6: the centre of the smaller disk (equal: the first's) is inside
            err[0] = 3
            err[1] = 0
            err[2] = second if a2 < a1 else first
            err[3] = first if a2 < a1 else second
            return ci, cf, nc, False
        if delta > 0.0:
            ux = (yx - xx) / d
            uy = (yy - xy) / d
            h = a1 - 0.5 * delta
            ci, cf, nc = _push(ci, cf, nc, first, second, v, kind, idx, xx + h * ux, xy + h * uy,
                               -ux, -uy, delta)
    return ci, cf, nc, True


@njit(cache=True)
def detect_nb(pos, ids, order, shp, s_nv, s_a, s_rb, p_off, gv, w_id, w_axis, w_pos, w_side,
              bar, rules, ci, cf, err):
    """All contacts at the current state (no forces). Returns (nc, ci, cf)."""
    n = pos.shape[0]
    nc = 0
    maxnv = 1
    for k in range(s_nv.shape[0]):
        if s_nv[k] > maxnv:
            maxnv = s_nv[k]
    fk = np.zeros(maxnv, np.int64)
    fi = np.zeros(maxnv, np.int64)
    for a in range(n):
        i = order[a]
        si = shp[i]
        ni = s_nv[si]
        ai = s_a[si]
        oi = p_off[i]
        for b in range(a + 1, n):
            j = order[b]
            sj = shp[j]
            nj = s_nv[sj]
            aj = s_a[sj]
            oj = p_off[j]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            rr = (s_rb[si] + s_rb[sj]) * PREFILTER
            if dx * dx + dy * dy >= rr * rr:
                continue
            do_pq = True
            do_qp = True
            if rules == RULES_CONTINUOUS:
                if ni == 1:
                    do_qp = False  # disk-disk once (P->Q); a disk's centre against a polygon
                elif nj == 1:
                    do_pq = False  # only the disk's centre is tested against the polygon
            # rules v1, disk-disk: found in both directions, Q -> P drops it (vertex-vertex)
            for v in range(ni):
                fk[v] = -1
                fi[v] = -1
            ok = True
            if do_pq:  # P -> Q: vertices of i against the core of j
                ci, cf, nc, ok = _vertices_on_core(i, j, oi, ni, oj, nj, ai, aj, gv, rules, True,
                                                   fk, fi, ci, cf, nc, err)
            if ok and do_qp:  # Q -> P: vertices of j against the core of i
                ci, cf, nc, ok = _vertices_on_core(j, i, oj, nj, oi, ni, aj, ai, gv, rules, False,
                                                   fk, fi, ci, cf, nc, err)
            if not ok:
                return nc, ci, cf
    # walls and the bar: every vertex (a disk's centre) against each line
    nw = w_id.shape[0]
    for a in range(n):
        i = order[a]
        si = shp[i]
        ni = s_nv[si]
        ai = s_a[si]
        oi = p_off[i]
        # contact-model.md 6: a centre on the wrong side of a line has gone through it
        for k in range(nw + 1):
            if k < nw:
                axis = w_axis[k]
                side = w_side[k]
                c = w_pos[k]
                wid = w_id[k]
            else:
                if bar[0] == 0.0:
                    break
                axis = 1
                side = -1.0
                c = bar[1]
                wid = BAR_ID
            if not side * (pos[i, axis] - c) > 0.0:
                err[0] = 4
                err[1] = wid
                err[2] = i
                err[3] = -wid
                return nc, ci, cf
        for v in range(ni):
            xx = gv[oi + v, 0]
            xy = gv[oi + v, 1]
            for k in range(nw + 1):
                if k < nw:
                    axis = w_axis[k]
                    side = w_side[k]
                    c = w_pos[k]
                    wid = w_id[k]
                else:
                    if bar[0] == 0.0:
                        break
                    axis = 1
                    side = -1.0
                    c = bar[1]
                    wid = BAR_ID
                if axis == 0:
                    d = side * (xx - c)
                else:
                    d = side * (xy - c)
                delta = ai - d
                if delta > 0.0:
                    if axis == 0:
                        nx = side
                        ny = 0.0
                    else:
                        nx = 0.0
                        ny = side
                    h = ai - 0.5 * delta
                    ci, cf, nc = _push(ci, cf, nc, i, -wid, v, KIND_WALL, -1, xx - h * nx,
                                       xy - h * ny, nx, ny, delta)
    return nc, ci, cf


@njit(cache=True)
def law_nb(nc, ci, cf, pos, vel, omega, mass, shp, s_a, bar, params, rules, update,
           h_keys, h_xi, force, torque, stats):
    """Contact law (contact-model.md 3) for the nc detected contacts; fills force, torque, cf[:, 5:],
    ci[:, 5]; returns the new history (keys sorted, xi)."""
    kn = params[0]
    kt = params[1]
    mu = params[2]
    zeta = params[3]
    dt = params[5]
    n = pos.shape[0]
    friction = mu > 0.0 and kt > 0.0
    force[:, :] = 0.0
    torque[:] = 0.0
    reaction = 0.0
    nh = h_keys.shape[0]
    for c in range(nc):
        i = ci[c, 0]
        j = ci[c, 1]
        kind = ci[c, 3]
        px = cf[c, 0]
        py = cf[c, 1]
        nx = cf[c, 2]
        ny = cf[c, 3]
        delta = cf[c, 4]
        tx = -ny
        ty = nx
        r1x = px - pos[i, 0]
        r1y = py - pos[i, 1]
        v1x = vel[i, 0] - omega[i] * r1y
        v1y = vel[i, 1] + omega[i] * r1x
        amin = s_a[shp[i]]
        if kind == KIND_WALL:
            v2x = 0.0
            v2y = bar[2] if j == -BAR_ID else 0.0
            meff = mass[i]
            r2x = 0.0
            r2y = 0.0
        else:
            r2x = px - pos[j, 0]
            r2y = py - pos[j, 1]
            v2x = vel[j, 0] - omega[j] * r2y
            v2y = vel[j, 1] + omega[j] * r2x
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
            if s_a[shp[j]] < amin:
                amin = s_a[shp[j]]
        if delta > amin:
            stats[0] += 1.0
            if delta / amin > stats[1]:
                stats[1] = delta / amin
        vrx = v1x - v2x
        vry = v1y - v2y
        vn = vrx * nx + vry * ny
        vt = vrx * tx + vry * ty
        fn = kn * delta
        if zeta != 0.0:
            fn = fn - 2.0 * zeta * math.sqrt(kn * meff) * vn
        if fn < 0.0:
            fn = 0.0
        key = contact_key(i, j, ci[c, 2], kind, ci[c, 4], n, rules)
        ci[c, 5] = key
        xi = 0.0
        ft = 0.0
        if friction:
            k = np.searchsorted(h_keys, key)
            if k < nh and h_keys[k] == key:
                xi = h_xi[k]
            if update:
                xi = xi + vt * dt
            ft = -kt * xi
            lim = mu * kn * delta
            if abs(ft) > lim:
                xi = _sign(xi) * lim / kt
                ft = -kt * xi
        fx = fn * nx + ft * tx
        fy = fn * ny + ft * ty
        cf[c, 5] = xi
        cf[c, 6] = fn
        cf[c, 7] = ft
        cf[c, 8] = fx
        cf[c, 9] = fy
        force[i, 0] += fx
        force[i, 1] += fy
        torque[i] += r1x * fy - r1y * fx
        if kind == KIND_WALL:
            if j == -BAR_ID:
                reaction -= fy
        else:
            force[j, 0] -= fx
            force[j, 1] -= fy
            torque[j] += r2x * (-fy) - r2y * (-fx)
    bar[7] = reaction
    if friction:
        keys = ci[:nc, 5].copy()
        srt = np.argsort(keys)
        new_keys = keys[srt]
        new_xi = cf[:nc, 5][srt].copy()
    else:
        new_keys = np.zeros(0, np.int64)
        new_xi = np.zeros(0, np.float64)
    return new_keys, new_xi


@njit(cache=True)
def evaluate_nb(pos, theta, vel, omega, mass, ids, order, shp, s_off, s_nv, s_verts, s_a, s_rb,
                p_off, gv, w_id, w_axis, w_pos, w_side, bar, params, rules, update,
                h_keys, h_xi, ci, cf, force, torque, err, stats):
    """One force evaluation. Returns (nc, ci, cf, new_keys, new_xi); on error (err[0] != 0)
    the history is returned unchanged and the forces are not updated."""
    global_vertices_nb(pos, theta, shp, s_off, s_nv, s_verts, p_off, gv)
    nc, ci, cf = detect_nb(pos, ids, order, shp, s_nv, s_a, s_rb, p_off, gv, w_id, w_axis,
                           w_pos, w_side, bar, rules, ci, cf, err)
    if err[0] != 0:
        return nc, ci, cf, h_keys, h_xi
    new_keys, new_xi = law_nb(nc, ci, cf, pos, vel, omega, mass, shp, s_a, bar, params, rules,
                              update, h_keys, h_xi, force, torque, stats)
    # the bar's total force: applied + reaction of the particles - viscous damping
    bar[6] = bar[4] + bar[7] - bar[5] * bar[2]
    return nc, ci, cf, new_keys, new_xi


@njit(cache=True)
def _half_kick(vel, omega, mass, inertia, force, torque, alpha, gamma, hdt):
    # D(f, v) = f - alpha |f| sign(v) (Cundall), then - gamma m v (the optional viscous
    # damping of docs/reference-dem.md; gamma = 0 in contact model v1)
    for i in range(vel.shape[0]):
        for d in range(2):
            f = force[i, d]
            if alpha != 0.0:
                f = f - alpha * abs(f) * _sign(vel[i, d])
            if gamma != 0.0:
                f = f - gamma * mass[i] * vel[i, d]
            vel[i, d] += hdt * f / mass[i]
        t = torque[i]
        if alpha != 0.0:
            t = t - alpha * abs(t) * _sign(omega[i])
        if gamma != 0.0:
            t = t - gamma * inertia[i] * omega[i]
        omega[i] += hdt * t / inertia[i]


@njit(cache=True)
def displacement_check_nb(vel, omega, shp, s_rb, dt, a_min, w_min, disp, done, err):
    """contact-model.md 6, after the drift: s_max = max_i (|v_i| + |omega_i| r_i) dt (NaN: inf);
    2 s_max > a_min / 2 records the run's first warning in disp[0:6], 2 s_max > w_min / 2
    the error in disp[6:12] and err (code 5). Returns True on the error."""
    smax = -1.0
    imax = -1
    for i in range(vel.shape[0]):
        s = (math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1])
             + abs(omega[i]) * s_rb[shp[i]]) * dt
        if s != s:
            s = math.inf
        if imax < 0 or s > smax:
            smax = s
            imax = i
    if imax < 0:
        return False
    s2 = 2.0 * smax
    k = -1
    if s2 > 0.5 * w_min:
        k = 6
    elif s2 > 0.5 * a_min and disp[0] == 0.0:
        k = 0
    if k < 0:
        return False
    disp[k] = 1.0
    disp[k + 1] = done
    disp[k + 2] = imax
    disp[k + 3] = math.sqrt(vel[imax, 0] * vel[imax, 0] + vel[imax, 1] * vel[imax, 1])
    disp[k + 4] = abs(omega[imax])
    disp[k + 5] = smax
    if k == 6:
        err[0] = 5
        err[1] = -1
        err[2] = imax
        err[3] = -1
        return True
    return False


@njit(cache=True)
def run_steps_nb(nsteps, pos, theta, vel, omega, mass, inertia, ids, order, shp, s_off, s_nv,
                 s_verts, s_a, s_rb, p_off, gv, w_id, w_axis, w_pos, w_side, bar, params, rules,
                 h_keys, h_xi, ci, cf, force, torque, err, stats, disp):
    """nsteps of velocity Verlet in the order of contact-model.md section 5. ``force``/``torque``/
    ``bar[6]`` must hold the forces of the previous evaluation. Returns (steps done, nc, ci,
    cf, h_keys, h_xi); steps done < nsteps on an error (err)."""
    dt = params[5]
    alpha = params[4]
    gamma = params[6]
    hdt = 0.5 * dt
    n = pos.shape[0]
    nc = 0
    for s in range(nsteps):
        _half_kick(vel, omega, mass, inertia, force, torque, alpha, gamma, hdt)
        for i in range(n):
            pos[i, 0] += dt * vel[i, 0]
            pos[i, 1] += dt * vel[i, 1]
            theta[i] += dt * omega[i]
        if bar[0] != 0.0:
            bar[2] += hdt * bar[6] / bar[3]
            bar[1] += dt * bar[2]
        if displacement_check_nb(vel, omega, shp, s_rb, dt, params[7], params[8], disp, s, err):
            return s, nc, ci, cf, h_keys, h_xi
        nc, ci, cf, h_keys, h_xi = evaluate_nb(pos, theta, vel, omega, mass, ids, order, shp,
                                               s_off, s_nv, s_verts, s_a, s_rb, p_off, gv, w_id,
                                               w_axis, w_pos, w_side, bar, params, rules, 1,
                                               h_keys, h_xi, ci, cf, force, torque, err, stats)
        if err[0] != 0:
            return s, nc, ci, cf, h_keys, h_xi
        _half_kick(vel, omega, mass, inertia, force, torque, alpha, gamma, hdt)
        if bar[0] != 0.0:
            bar[2] += hdt * bar[6] / bar[3]
    return nsteps, nc, ci, cf, h_keys, h_xi
