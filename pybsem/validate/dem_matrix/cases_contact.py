"""Cases of bodies held in contact: ``mass`` (a light particle squeezed by a heavy one, the
largest stable dt), ``parallel`` (near-parallel edges), ``corner`` (a vertex sliding over a
corner) and ``overlap`` (overlaps approaching and beyond the sphero-radius)."""

import math

import numpy as np

from ...shapes import disk
from .scenes import (A, AREA, DISK, KN, RHO, SQUARE, H, SimError, codes, open_scene,
                     square_of_area)


# ------------------------------------------------------------------------------------------
# case: mass ratio 1:1000
# ------------------------------------------------------------------------------------------

LIGHT_DISK = disk(DISK.sphero_radius / math.sqrt(1000.0), name="light_disk")
LIGHT_SQUARE = square_of_area(AREA / 1000.0, 1e-4, "light_square")
HEAVY_SQUARE = square_of_area(AREA, 1e-3, "heavy_square")


def column_scene(kind, force=-2000.0, kn=KN):
    """A light particle on the floor (ylo = 0), a heavy one on it, the bar on top pushing with
    `force`, all at the static equilibrium of the linear springs. Returns shapes, parts, walls,
    bar (the light one is particle 0)."""
    F = -force
    if kind == "disks":
        r, R = LIGHT_DISK.sphero_radius, DISK.sphero_radius
        d = F / kn
        yl = r - d
        yh = yl + r + R - d
        shapes = [LIGHT_DISK, DISK]
        parts = [dict(shape=0, x=0.0, y=yl, vy=1e-3), dict(shape=1, x=0.0, y=yh)]
        ybar = yh + R - d
    else:
        al, ah = LIGHT_SQUARE.sphero_radius, HEAVY_SQUARE.sphero_radius
        cl = LIGHT_SQUARE.vertices[1, 0] - LIGHT_SQUARE.vertices[0, 0]
        ch = HEAVY_SQUARE.vertices[1, 0] - HEAVY_SQUARE.vertices[0, 0]
        d = F / (2 * kn)
        yl = al - d + cl / 2
        yh = yl + cl / 2 + (al + ah - d) + ch / 2
        shapes = [LIGHT_SQUARE, HEAVY_SQUARE]
        parts = [dict(shape=0, x=0.0, y=yl, vy=1e-3, w=1.0), dict(shape=1, x=0.0, y=yh)]
        ybar = yh + ch / 2 + ah - d
    return shapes, parts, {"ylo": 0.0}, dict(y=ybar, mass=3.0, force=force, damping=0.0)


def predicted_factor(kind, kn=KN, eps=1e-9):
    """Linearised stability limit of the light particle (the heavy one and the bar held):
    the largest f with dt = f * 2 sqrt(m_min / kn) stable, f = 1 / (omega_max sqrt(m / kn)),
    omega_max^2 the largest eigenvalue of M^-1 K, K by central differences of the reference
    forces."""
    from ...dem import Scene

    shapes, parts, walls, bar = column_scene(kind, kn=kn)
    sc = Scene(shapes, [p["shape"] for p in parts], [(p["x"], p["y"]) for p in parts],
               [p.get("theta", 0.0) for p in parts], kn=kn, kt=0.0, mu=0.0, density=RHO,
               walls=walls, bar=bar, dt=1e-9)
    q0 = np.array([sc.positions[0, 0], sc.positions[0, 1], sc.theta[0]])

    def gen(q):
        p = sc.positions.copy()
        p[0] = q[:2]
        t = sc.theta.copy()
        t[0] = q[2]
        sc.positions, sc.theta = p, t
        r = sc.compute_forces(update_history=False)
        return np.array([r.force[0, 0], r.force[0, 1], r.torque[0]])

    K = np.zeros((3, 3))
    for j in range(3):
        step = eps if j < 2 else eps / 0.001
        dq = np.zeros(3)
        dq[j] = step
        K[:, j] = -(gen(q0 + dq) - gen(q0 - dq)) / (2 * step)
    m, inertia = sc.mass[0], sc.inertia[0]
    Mi = np.diag([1 / m, 1 / m, 1 / inertia])
    w2 = float(np.max(np.real(np.linalg.eigvals(Mi @ K))))
    return 1.0 / (math.sqrt(w2) * math.sqrt(m / kn)), w2 * m / kn


def case_mass(factors=(0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.7, 0.75, 0.8, 1.0), steps=3000,
              kinds=("disks", "squares")):
    rows = []
    for kind in kinds:
        fpred, k_eff = predicted_factor(kind)
        shapes = column_scene(kind)[0]
        m_min = RHO * shapes[0].area
        m_max = RHO * shapes[1].area
        for name, cls, extra in codes():
            results = []
            for f in factors:
                dt = f * 2 * math.sqrt(m_min / KN)
                shapes, parts, walls, bar = column_scene(kind)
                try:
                    sc = open_scene(cls, shapes, parts, extra, kn=KN, dt=dt,
                               dt_safety=max(f * 1.000001, 0.2) if f > 0.2 else None,
                               walls=walls, bar=bar, box=(-0.1, 0.1, -0.01, 0.2))
                except SimError as exc:
                    results.append((f, "refused", float("nan"), str(exc)))
                    continue
                try:
                    vmax, err = 0.0, None
                    for _ in range(10):
                        try:
                            sc.run(steps // 10)
                        except SimError as exc:
                            err = str(exc)
                            break
                        s = sc.state()
                        v = float(np.hypot(*s["vel"][0]))
                        if not np.isfinite(v):
                            err = "NaN velocity"
                            break
                        vmax = max(vmax, v)
                    grow = vmax / 1e-3
                    if err:
                        outcome = "error: " + err
                    elif grow > 100:
                        outcome = "unstable"
                    else:
                        outcome = "stable"
                    results.append((f, outcome, grow, err))
                finally:
                    sc.close()
            stable = [f for f, o, g, e in results if o == "stable"]
            first_bad = [f for f, o, g, e in results if o != "stable" and o != "refused"]
            for f, o, g, e in results:
                rows.append(dict(scene=kind, code=name, mass_ratio=m_max / m_min, factor=f,
                                 dt=f * 2 * math.sqrt(m_min / KN), outcome=o,
                                 v_growth=g, predicted=fpred))
            rows.append(dict(scene=kind, code=name, mass_ratio=m_max / m_min, factor="summary",
                             dt="", outcome=f"largest stable f = {max(stable) if stable else 'none'}"
                             f", first unstable {min(first_bad) if first_bad else 'none'}",
                             v_growth="", predicted=fpred))
    return dict(name="mass", rows=rows)


# ------------------------------------------------------------------------------------------
# case: near-parallel edges
# ------------------------------------------------------------------------------------------

def parallel_parts(layout, angle, delta0=1e-4):
    """Square A at the origin, square B above it, rotated by `angle` about its centre, the
    faces overlapping by delta0. "offset": B shifted by H (a vertex of each on the other's
    face interior: two vertex-edge contacts); "aligned": corners above corners."""
    x = H if layout == "offset" else 0.0
    y = 2 * H + 2 * A - delta0
    return [SQUARE], [dict(shape=0, x=0.0, y=0.0), dict(shape=0, x=x, y=y, theta=angle)]


def case_parallel(angles=(-1e-3, -1e-6, 0.0, 1e-6, 1e-3), layouts=("offset", "aligned"),
                  delta0=1e-4):
    rows = []
    for name, cls, extra in codes(include_v1=True):
        for layout in layouts:
            shapes, parts = parallel_parts(layout, 0.0, delta0)
            sc = open_scene(cls, shapes, parts, extra, kn=KN)
            try:
                res = []
                for ang in angles:
                    sc.set_atom(1, theta=ang)
                    f, t = sc.forces()
                    res.append((ang, f[1].copy(), t[1]))
            finally:
                sc.close()
            f0 = [r for r in res if r[0] == 0.0][0]
            # Lipschitz bound of the two overlaps in the angle: each contact's delta moves by
            # at most (H + A) |angle|, the lever of a contact is below sqrt(2) (H + A)
            for ang, f, t in res:
                dF = float(np.hypot(*(f - f0[1])))
                dT = abs(t - f0[2])
                boundF = 4 * KN * (H + A) * abs(ang)
                boundT = 4 * KN * (H + A) ** 2 * math.sqrt(2) * abs(ang) + 2 * KN * delta0 * \
                    (H + A) * abs(ang)
                rows.append(dict(code=name, layout=layout, angle=ang, Fx=f[0], Fy=f[1], torque=t,
                                 dF=dF, dF_bound=boundF, dtorque=dT, dtorque_bound=boundT,
                                 continuous=bool(dF <= boundF * (1 + 1e-9) + 1e-9 * KN * delta0 and
                                                 dT <= boundT * (1 + 1e-9) + 1e-11 * KN * delta0)))
    return dict(name="parallel", rows=rows)


# ------------------------------------------------------------------------------------------
# case: a vertex over a corner
# ------------------------------------------------------------------------------------------

def corner_parts(xrel, delta0=5e-4):
    """A diamond (square at 45 degrees) whose bottom vertex is at height H + 2A - delta0 (an
    overlap delta0 with A's top face) and at x = H + xrel (xrel = 0: over A's corner)."""
    yv = H + 2 * A - delta0
    r = H * math.sqrt(2)
    return [SQUARE], [dict(shape=0, x=0.0, y=0.0), dict(shape=0, x=H + xrel, y=yv + r,
                                                        theta=math.pi / 4)]


def case_corner(span=3e-3, n=241, delta0=5e-4, eps=1e-9):
    rows, curves = [], []
    xs = np.linspace(-span, span, n)
    for name, cls, extra in codes(include_v1=True):
        shapes, parts = corner_parts(0.0, delta0)
        sc = open_scene(cls, shapes, parts, extra, kn=KN)
        try:
            F = []
            for x in xs:
                sc.set_atom(1, x=H + x)
                f, t = sc.forces()
                F.append((f[1, 0], f[1, 1], t[1]))
            F = np.array(F)
            jumps = {}
            for x0 in (0.0,):
                sc.set_atom(1, x=H + x0 - eps)
                fa, ta = sc.forces()
                sc.set_atom(1, x=H + x0 + eps)
                fb, tb = sc.forces()
                jumps[x0] = float(np.hypot(*(fb[1] - fa[1])))
        finally:
            sc.close()
        step = xs[1] - xs[0]
        dF = np.hypot(np.diff(F[:, 0]), np.diff(F[:, 1]))
        # Lipschitz of a continuous v2 force: each of the (at most two) contacts has
        # |d(kn delta)/dx| <= kn, and the direction turns at most by |dx| / (2A - delta) ...
        fmax = float(np.max(np.hypot(F[:, 0], F[:, 1])))
        curves.append(dict(code=name, x=xs.tolist(), fx=F[:, 0].tolist(), fy=F[:, 1].tolist(),
                           torque=F[:, 2].tolist()))
        rows.append(dict(code=name, max_force=fmax, max_step_dF=float(dF.max()), step=step,
                         max_dF_per_kn_step=float(dF.max() / (KN * step)),
                         jump_at_corner=jumps[0.0], jump_over_kn_delta=jumps[0.0] / (KN * delta0)))
    return dict(name="corner", rows=rows, curves=curves, delta0=delta0)


# ------------------------------------------------------------------------------------------
# case: overlaps approaching and exceeding the sphero-radius
# ------------------------------------------------------------------------------------------

def case_overlap(ratios=(0.5, 0.9, 0.99, 1.0, 1.01, 1.5, 1.99, 2.0, 2.01)):
    """Square B above A, offset by H (two vertex-edge contacts of overlap delta each), both
    a = A: delta > A warns, delta >= 2 A puts a vertex on or inside a core."""
    rows = []
    for name, cls, extra in codes():
        for rt in ratios:
            delta = rt * A
            shapes = [SQUARE]
            y = 2 * H + 2 * A - delta
            parts = [dict(shape=0, x=0.0, y=0.0), dict(shape=0, x=H, y=y)]
            sc = None
            try:
                sc = open_scene(cls, shapes, parts, extra, kn=KN)
                f, t = sc.forces()
                fy = float(f[1, 1])
                err = None
            except SimError as exc:
                fy, err = float("nan"), str(exc)
            ws = sc.warnings() if sc is not None else []
            if sc is not None:
                sc.close()
            warn = [w for w in ws if "overlap" in w or "sphero" in w]
            if err:
                outcome = "error"
            elif not np.isfinite(fy):
                outcome = "NaN"
            elif warn:
                outcome = "warning"
            else:
                outcome = "ok"
            rows.append(dict(code=name, delta_a=rt, outcome=outcome,
                             Fy_over_2kn_delta=(fy / (2 * KN * delta)) if err is None else "",
                             message=(err or (warn[0] if warn else ""))))
    return dict(name="overlap", rows=rows)


