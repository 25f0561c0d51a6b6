"""Cases of two bodies colliding head-on: ``kn`` (the stiffness sweep at a fixed dt, guarded
and unguarded), ``dt`` (the order of a collision's error as dt is halved) and ``fast``
(large displacements per step: overlap, error, tunnelling)."""

import math
import re

import numpy as np

from .scenes import (A, DISK, KN, OCTAGON, RHO, SQUARE, H, PluginScene, SimError, codes, fmt_g,
                     open_scene)


# ------------------------------------------------------------------------------------------
# collision scenes (two bodies approaching along x)
# ------------------------------------------------------------------------------------------

def collision_parts(kind, gap, v0=0.5, spin=5.0):
    """Two bodies closing at 2 v0 with a surface gap `gap`: "disks" (head-on), "polygons" (a
    diamond's vertex onto a square's face, through both centres, the diamond spinning),
    "polygons-offset" (the same 3 mm off the centres: both bodies start rotating)."""
    if kind == "disks":
        R = DISK.sphero_radius
        return [DISK], [dict(shape=0, x=0.0, y=0.0, vx=v0), dict(shape=0, x=2 * R + gap, y=0.0, vx=-v0)]
    y = 0.003 if kind == "polygons-offset" else 0.0
    return [SQUARE], [dict(shape=0, x=0.0, y=0.0, theta=0.0, vx=v0),
                      dict(shape=0, x=H + 2 * A + H * math.sqrt(2) + gap, y=y,
                           theta=math.pi / 4, vx=-v0, w=spin)]


def _collide(cls, extra, kind, dt, phase, kn=KN, zeta=0.0, v0=0.5, dt_safety=None, margin=2.0):
    """One collision from a gap of (2 + phase) v_rel dt: (v_after (2, 2), omega, E0, E1,
    max delta/a seen in warnings or None, error message or None)."""
    vrel = 2 * v0
    gap = (2.0 + phase) * vrel * dt
    shapes, parts = collision_parts(kind, gap, v0)
    m = RHO * shapes[0].area
    tc = math.pi * math.sqrt(0.5 * m / kn)
    n = int(math.ceil((gap / vrel + margin * tc) / dt)) + 5
    sc = open_scene(cls, shapes, parts, extra, kn=kn, zeta=zeta, dt=dt, dt_safety=dt_safety,
               box=(-0.5, 0.5, -0.5, 0.5))
    try:
        sc.run(0)
        e0 = sc.energy()
        err = None
        try:
            sc.run(n)
        except SimError as exc:
            err = str(exc)
        s = sc.state()
        e1 = sc.energy() if err is None else float("nan")
        return dict(v=s["vel"], omega=s["omega"], e0=e0, e1=e1, err=err, warnings=sc.warnings(),
                    steps=n)
    finally:
        sc.close()


def _ratio_from_warnings(ws):
    best = None
    for w in ws:
        m = re.search(r"largest delta/a = ([0-9.eE+-]+)", w)
        if m:
            best = max(best or 0.0, float(m.group(1).rstrip(".)")))
        m = re.search(r"largest delta/min\(a\) = ([0-9.eE+-]+)", w) or \
            re.search(r"largest delta/\w+ ([0-9.eE+-]+)", w)
        if m and best is None:
            try:
                best = float(m.group(1).rstrip(".)"))
            except ValueError:
                pass
    return best


def slope(dts, errs):
    """The least-squares slope of log(err) against log(dt): the order of the error."""
    d, e = np.log(np.asarray(dts, float)), np.log(np.maximum(np.asarray(errs, float), 1e-300))
    return float(np.polyfit(d, e, 1)[0])


# ------------------------------------------------------------------------------------------
# case: kn sweep at a fixed dt
# ------------------------------------------------------------------------------------------

def case_kn(kns=(1e6, 1e7, 1e8, 1e9, 3e9, 1e10, 3e10, 1e11), dt=1e-5, phases=4,
            kinds=("disks", "polygons")):
    rows = []
    for name, cls, extra in codes():
        for kind in kinds:
            m = RHO * (DISK if kind == "disks" else SQUARE).area
            for kn in kns:
                limit = 0.2 * 2 * math.sqrt(m / kn)
                # guarded: the default dt_safety
                try:
                    r = _collide(cls, extra, kind, dt, 0.0, kn=kn)
                    guard = "runs" if r["err"] is None else "error: " + r["err"]
                except SimError as exc:
                    guard = "refused: " + str(exc)
                # unguarded
                gains, errs, ratios = [], [], []
                for ph in range(phases):
                    try:
                        r = _collide(cls, extra, kind, dt, ph / phases, kn=kn, dt_safety=1e6)
                    except SimError as exc:
                        errs.append(str(exc))
                        continue
                    if r["err"]:
                        errs.append(r["err"])
                    else:
                        gains.append(r["e1"] / r["e0"])
                    rr = _ratio_from_warnings(r["warnings"])
                    if rr is not None:
                        ratios.append(rr)
                gmax = max(gains) if gains else float("nan")
                gmin = min(gains) if gains else float("nan")
                if errs:
                    outcome = "error: " + errs[0]
                elif not (np.isfinite(gmax) and np.isfinite(gmin)):
                    outcome = "NaN"
                elif gmax > 2.0:
                    outcome = f"blows up: energy x{fmt_g(gmax)}"
                elif gmax > 1.05 or gmin < 0.95:
                    outcome = f"inaccurate: E1/E0 {fmt_g(gmin)} ... {fmt_g(gmax)}"
                else:
                    outcome = "ok"
                w = math.sqrt(kn / (0.5 * m)) * dt
                rows.append(dict(code=name, scene=kind, kn=kn, omega_dt=w, dt_limit=limit,
                                 guard=guard, E1_E0_min=gmin, E1_E0_max=gmax, unguarded=outcome))
    return dict(name="kn", rows=rows)


# ------------------------------------------------------------------------------------------
# case: time-step sweep, order of the collision error
# ------------------------------------------------------------------------------------------

def exact_rebound_disks(v_rel, kn, m_eff, zeta):
    """Exact relative rebound speed of the clamped linear spring-dashpot (F = max(0, kn delta
    + c delta'), c = 2 zeta sqrt(kn m_eff)), from delta = 0 at closing speed v_rel."""
    if zeta == 0.0:
        return v_rel
    w = math.sqrt(kn / m_eff)
    wd = w * math.sqrt(1 - zeta * zeta)

    def d(t):
        return v_rel / wd * math.exp(-zeta * w * t) * math.sin(wd * t)

    def dd(t):
        return v_rel * math.exp(-zeta * w * t) * (math.cos(wd * t) - zeta * w / wd * math.sin(wd * t))

    def force(t):
        return w * w * d(t) + 2 * zeta * w * dd(t)

    from scipy.optimize import brentq

    # force positive at t=0+, becomes zero before delta returns to 0 (t = pi / wd)
    t = brentq(force, 1e-3 / wd, math.pi / wd, xtol=1e-18, rtol=1e-15)
    return -dd(t)


class Collider:
    """One open scene re-used for many collisions (state and dt reset before each)."""

    def __init__(self, cls, extra, kind, zeta=0.0, v0=0.5, dt=1e-6):
        self.kind, self.v0, self.cls = kind, v0, cls
        self.shapes, parts = collision_parts(kind, 0.01, v0)
        self.m = RHO * self.shapes[0].area
        self.sc = open_scene(cls, self.shapes, parts, extra, kn=KN, zeta=zeta, dt=dt,
                        box=(-0.5, 0.5, -0.5, 0.5))

    def once(self, dt, phase, margin=2.0):
        vrel = 2 * self.v0
        gap = (2.0 + phase) * vrel * dt
        _, parts = collision_parts(self.kind, gap, self.v0)
        sc = self.sc
        if isinstance(sc, PluginScene):
            sc._cmd(f"timestep {dt!r}")
        else:
            sc.s.dt = dt
        for k, p in enumerate(parts):
            sc.set_atom(k, x=p["x"], y=p["y"], theta=p.get("theta", 0.0), vx=p.get("vx", 0.0),
                        vy=p.get("vy", 0.0), w=p.get("w", 0.0))
        tc = math.pi * math.sqrt(0.5 * self.m / KN)
        n = int(math.ceil((gap / vrel + margin * tc) / dt)) + 5
        sc.run(0)
        e0 = sc.energy()
        sc.run(n)
        st = sc.state()
        return dict(v=st["vel"], omega=st["omega"], e0=e0, e1=sc.energy())

    def close(self):
        self.sc.close()


def case_dt(dts=(8e-6, 4e-6, 2e-6, 1e-6, 5e-7, 2.5e-7), phases=8, durations=4,
            variants=(("disks", 0.0), ("polygons", 0.0), ("polygons-offset", 0.0),
                      ("disks", 0.3))):
    """The largest error over a 2-D phase ensemble: `phases` entry phases (the gap shifted by
    a fraction of v_rel dt) times `durations` exit phases (dt scaled by 1 + j / (durations
    N_c), N_c = T_c / dt the steps in contact: the exit kink moves by j / durations of a
    step while dt changes by less than 1 / N_c). With one phase only, the entry and exit
    errors add or cancel depending on frac(T_c / dt) and the ratios scatter (2.6 to 60)."""
    rows, curves = [], []
    v0 = 0.5
    for name, cls, extra in codes():
        for kind, zeta in variants:
            col = Collider(cls, extra, kind, zeta=zeta, v0=v0, dt=max(dts))
            verr, eerr = [], []
            try:
                for dt in dts:
                    ve, ee = 0.0, 0.0
                    nc = math.pi * math.sqrt(0.5 * col.m / KN) / dt
                    for j in range(durations):
                        dtj = dt * (1.0 + j / (durations * nc))
                        for ph in range(phases):
                            r = col.once(dtj, ph / phases)
                            if kind == "disks":
                                vr = r["v"][1, 0] - r["v"][0, 0]
                                ex = exact_rebound_disks(2 * v0, KN, 0.5 * col.m, zeta)
                                ve = max(ve, abs(vr - ex) / (2 * v0))
                            ee = max(ee, abs(r["e1"] - r["e0"]) / r["e0"])
                    verr.append(ve)
                    eerr.append(ee)
            finally:
                col.close()
            label = f"{kind}" + (f", damp_normal {zeta:g}" if zeta else ", elastic")
            measure = "rebound speed" if kind == "disks" else "energy"
            err = verr if kind == "disks" else eerr
            curves.append(dict(code=name, label=label, dts=list(dts), err=list(err),
                               measure=measure))
            ratios = [err[i] / err[i + 1] if err[i + 1] > 0 else float("inf")
                      for i in range(len(err) - 1)]
            rows.append(dict(code=name, collision=label, measure=measure,
                             errors=" / ".join(fmt_g(e, 2) for e in err),
                             ratios=" / ".join(fmt_g(x, 3) for x in ratios),
                             order=slope(dts[-3:], err[-3:]),
                             energy_errors=(" / ".join(fmt_g(e, 2) for e in eerr) if not zeta
                                            else "(dissipative)")))
    return dict(name="dt", rows=rows, curves=curves, dts=list(dts), phases=phases,
                durations=durations)



# ------------------------------------------------------------------------------------------
# case: fast particles
# ------------------------------------------------------------------------------------------

def case_fast(vdt_a=(0.1, 0.3, 0.5, 1.0, 2.0, 10.0, 100.0, 300.0), dt=1e-5, kn=KN,
              kinds=("octagons", "disks")):
    """Two bodies closing head-on at a relative speed v with v dt = vdt_a * a_min (octagons:
    a vertex onto a face through both centres, a = 1 mm; disks: a = R = 2 cm), from a gap of
    v dt / 2: the largest overlap, the warning, the error, and whether they end on the far side
    of each other (tunnelled). Predicted largest overlap (no rotation, energy balance):
    v sqrt(m_eff / kn)."""
    rows = []
    hw = OCTAGON.bounding_radius - A
    apo = hw * math.cos(math.pi / 8)
    for name, cls, extra in codes():
        for kind in kinds:
            shp = OCTAGON if kind == "octagons" else DISK
            a = shp.sphero_radius
            m = RHO * shp.area
            for q in vdt_a:
                v = q * a / dt
                gap = 0.5 * v * dt
                if kind == "octagons":
                    x0 = apo + hw + 2 * A + gap
                    parts = [dict(shape=0, x=0.0, y=0.0, theta=math.pi / 8, vx=0.5 * v),
                             dict(shape=0, x=x0, y=0.0, theta=0.0, vx=-0.5 * v)]
                else:
                    parts = [dict(shape=0, x=0.0, y=0.0, vx=0.5 * v),
                             dict(shape=0, x=2 * a + gap, y=0.0, vx=-0.5 * v)]
                tc = math.pi * math.sqrt(0.5 * m / kn)
                n = int(math.ceil(3 * tc / dt)) + 4
                err, sc = None, None
                half = 0.5 * v * dt * (n + 2) + 1.0
                try:
                    sc = open_scene(cls, [shp], parts, extra, kn=kn, dt=dt, box=(-half, half, -1.0, 1.0))
                    sc.run(0)
                    e0 = sc.energy()
                    sc.run(n)
                    s_ = sc.state()
                    e1 = sc.energy()
                    sep = s_["pos"][1, 0] - s_["pos"][0, 0]
                    tunnelled = bool(sep < 0)
                except SimError as exc:
                    err = str(exc)
                    e0 = e1 = float("nan")
                    tunnelled = False
                ws = sc.warnings() if sc is not None else []
                if sc is not None:
                    sc.close()
                da = _ratio_from_warnings(ws)
                warn = [w for w in ws if "overlap" in w or "sphero" in w]
                if err:
                    outcome = "error"
                elif not np.isfinite(e1):
                    outcome = "NaN"
                elif tunnelled:
                    outcome = "tunnelled, warning" if warn else "**tunnelled, silent**"
                elif warn:
                    outcome = "warning"
                else:
                    outcome = "ok"
                rows.append(dict(code=name, scene=kind, vdt_over_a=q, v=v,
                                 predicted_delta_a=v * math.sqrt(0.5 * m / kn) / a,
                                 outcome=outcome, warned_delta_a=da if da is not None else "",
                                 E1_E0=(e1 / e0) if err is None else "",
                                 message=err or (warn[0] if warn else "")))
    return dict(name="fast", rows=rows)


