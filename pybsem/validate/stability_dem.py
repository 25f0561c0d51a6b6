"""The DEM half of the stability matrix (issue 5): ``python -m pybsem.validate stability
--part dem`` measures every case on the LAMMPS plugin (through ``pybsem.lammps_plugin``,
so ``BSEM_PLUGIN`` or the installed plugin) and on the reference DEM (``pybsem.dem``),
writes ``OUT/figures/stability_dem_rows.csv``, the figures ``OUT/figures/stability_dem_*.png``
and the ``## DEM`` section of ``OUT/stability.md`` (only that section is replaced).

Cases (``--cases``, comma separated; default all):

- ``kn``: kn from 1e6 to 1e11 N/m at dt = 1e-5 s, guarded (default dt_safety) and unguarded
  (dt_safety raised): where a collision gains energy, and what the guard says.
- ``dt``: rebound velocity and energy error of a collision against dt (halved), the order.
- ``mass``: a light particle (1:1000) squeezed by a heavy one: the largest stable dt
  against the guard's (which uses m_min) and against the linearised prediction.
- ``parallel``: near-parallel edges at angles 0, +-1e-6, +-1e-3 rad: force and torque.
- ``corner``: a vertex sliding over a corner: force along the path (plugin, v2, v1).
- ``overlap``: delta/a -> 1 and beyond: the warning, then the core error.
- ``fast``: large displacement per step: overlap, error, tunnelling.
- ``quasistatic``: steps to the quasi-static criteria against the damping (plugin's
  ``inputs/uniaxial.in`` at 4 x 3 octagons, and the reference's ``uniaxial_scene``).

Each case runs in its own process (``spawn``) with a timeout, so a crash or a hang is
recorded as such. Every function ``case_*`` returns a dict (title, columns, rows, notes,
figure data) and is what ``tests/test_stability_dem.py`` calls, with smaller parameters.
"""

from __future__ import annotations

import csv
import math
import os
import re
import shutil
import tempfile
import time
import warnings

import numpy as np

from .._files import atomic_write_text

from ..shapes import disk, make_shape, regular_polygon, write_shape_file

CASES = ("kn", "dt", "mass", "parallel", "corner", "overlap", "fast", "quasistatic")
KN, KT, MU = 6.0e8, 1.2e7, 0.5
RHO = 2500.0
AREA = 4.0 * math.pi * 1e-4          # the paper's particles: 4 pi cm^2
A = 1e-3                             # the paper's sphero-radius
H = 0.01                             # half side of the test square's core

DISK = disk(math.sqrt(AREA / math.pi), name="disk")                      # R = 2 cm
SQUARE = make_shape("square", [(-H, -H), (H, -H), (H, H), (-H, H)], A)   # 2 cm core, a = 1 mm
OCTAGON = regular_polygon(8, AREA, A, name="octagon")


def square_of_area(area, a, name):
    """A square spheropolygon of the given area and sphero-radius."""
    c = -2.0 * a + math.sqrt(4.0 * a * a - math.pi * a * a + area)
    return make_shape(name, [(-c / 2, -c / 2), (c / 2, -c / 2), (c / 2, c / 2), (-c / 2, c / 2)], a)


class SimError(RuntimeError):
    """A LAMMPS error (or the reference DEM's ContactError / ValueError), message cleaned."""


def _clean(msg):
    msg = str(msg).strip()
    msg = re.sub(r"^ERROR( on proc \d+)?: ", "", msg)
    msg = re.sub(r"\s*\([^()]*\.cpp:\d+\)", "", msg)
    return msg.splitlines()[0] if msg else msg


def plugin_available():
    try:
        from ..lammps_plugin import plugin_path

        plugin_path()
        import lammps  # noqa: F401
    except Exception as exc:      # noqa: BLE001
        return str(exc)
    return None


# ------------------------------------------------------------------------------------------
# two drivers with one interface: the plugin (LAMMPS through Python) and pybsem.dem
# ------------------------------------------------------------------------------------------


class PluginScene:
    """A small LAMMPS scene with the plugin. parts: dicts shape (0-based into shapes), x, y,
    theta, vx, vy, w. walls: {"ylo": 0.0, ...}; bar: dict(y, mass, force, damping, velocity).
    Raises SimError with LAMMPS' message."""

    code = "plugin"

    def __init__(self, shapes, parts, kn=KN, kt=0.0, mu=0.0, zeta=0.0, dt=1e-5,
                 dt_safety=None, alpha=0.0, walls=None, bar=None, box=(-1.0, 1.0, -1.0, 1.0),
                 skin=0.002, rules=None):
        from ..lammps_plugin import open_lammps

        self.shapes = list(shapes)
        self.dir = tempfile.mkdtemp(prefix="bsem_stab_")
        self.screen = os.path.join(self.dir, "screen.txt")
        write_shape_file(os.path.join(self.dir, "shapes.txt"), self.shapes)
        self.n = len(parts)
        self.shape_of = [p["shape"] for p in parts]
        self.lmp = open_lammps(["-log", "none", "-screen", self.screen, "-nocite"])
        xlo, xhi, ylo, yhi = box
        cmds = ["units si", "dimension 2", "atom_style sphere", "boundary f f p", "newton off",
                "comm_modify vel yes", "atom_modify map array",
                f"region box block {xlo!r} {xhi!r} {ylo!r} {yhi!r} -0.5 0.5 units box",
                "create_box 1 box"]
        for p in parts:
            cmds.append(f"create_atoms 1 single {float(p['x'])!r} {float(p['y'])!r} 0.0 units box")
        cmds.append(f"fix shp all bsem/shape {os.path.join(self.dir, 'shapes.txt')} density {RHO!r}")
        for k, p in enumerate(parts, start=1):
            cmds.append(f"set atom {k} i_shape {p['shape'] + 1} d_theta {float(p.get('theta', 0.0))!r}")
            cmds.append(f"set atom {k} vx {float(p.get('vx', 0.0))!r} vy {float(p.get('vy', 0.0))!r} "
                        f"omega 0 0 {float(p.get('w', 0.0))!r}")
        ps = f"pair_style bsem kn {kn!r} kt {kt!r} mu {mu!r} damp_normal {zeta!r}"
        if dt_safety is not None:
            ps += f" dt_safety {dt_safety!r}"
        cmds += [ps, "pair_coeff * *", f"neighbor {skin!r} bin",
                 "neigh_modify delay 0 every 1 check yes", f"timestep {dt!r}",
                 f"fix move all bsem/nve2d damp_local {alpha!r}"]
        if walls:
            cmds.append("fix box all bsem/wall " + " ".join(f"{k} {float(v)!r}" for k, v in walls.items()))
        if bar:
            cmds.append(f"fix bar all bsem/bar y {float(bar['y'])!r} force {float(bar['force'])!r} "
                        f"mass {float(bar['mass'])!r} damping {float(bar.get('damping', 0.0))!r} "
                        f"velocity {float(bar.get('velocity', 0.0))!r}")
        self.dt = dt
        try:
            for c in cmds:
                self.lmp.command(c)
        except Exception as exc:      # noqa: BLE001
            self.close()
            raise SimError(_clean(exc)) from None
        self._stepped = False

    def _cmd(self, c):
        try:
            self.lmp.command(c)
        except Exception as exc:      # noqa: BLE001
            raise SimError(_clean(exc)) from None

    def run(self, n):
        self._cmd(f"run {int(n)} post no")

    def forces(self):
        """Static evaluation (run 0): forces (n, 2), torques (n,)."""
        self._cmd("run 0 post no")
        s = self.state()
        return s["f"], s["torque"]

    def set_atom(self, k, **kw):
        """k 0-based; kw: x, y, theta, vx, vy, w."""
        names = {"x": "x", "y": "y", "theta": "d_theta", "vx": "vx", "vy": "vy"}
        parts = [f"{names[key]} {float(v)!r}" for key, v in kw.items() if key in names]
        if "w" in kw:
            parts.append(f"omega 0 0 {float(kw['w'])!r}")
        self._cmd(f"set atom {k + 1} " + " ".join(parts))

    def state(self):
        L = self.lmp
        n = L.extract_global("nlocal")
        ids = np.array(L.numpy.extract_atom("id")[:n])
        o = np.argsort(ids)
        x = np.array(L.numpy.extract_atom("x")[:n])[o]
        v = np.array(L.numpy.extract_atom("v")[:n])[o]
        w = np.array(L.numpy.extract_atom("omega")[:n])[o]
        f = np.array(L.numpy.extract_atom("f")[:n])[o]
        t = np.array(L.numpy.extract_atom("torque")[:n])[o]
        th = np.array(L.numpy.extract_atom("d_theta")[:n])[o]
        m = np.array(L.numpy.extract_atom("rmass")[:n])[o]
        return dict(pos=x[:, :2].copy(), vel=v[:, :2].copy(), omega=w[:, 2].copy(),
                    f=f[:, :2].copy(), torque=t[:, 2].copy(), theta=th.copy(), mass=m)

    def energy(self):
        s = self.state()
        inertia = np.array([self.shapes[k].inertia for k in self.shape_of]) * s["mass"]
        ke = 0.5 * float(np.sum(s["mass"] * np.sum(s["vel"] ** 2, axis=1)) +
                         np.sum(inertia * s["omega"] ** 2))
        return ke + float(self.lmp.get_thermo("pe"))

    def output(self):
        try:
            self.lmp.flush_buffers()
        except Exception:      # noqa: BLE001
            pass
        try:
            with open(self.screen) as fh:
                return fh.read()
        except OSError:
            return ""

    def warnings(self):
        return [ln.strip() for ln in self.output().splitlines() if ln.startswith("WARNING")]

    def close(self):
        if getattr(self, "lmp", None) is not None:
            try:
                self.lmp.close()
            except Exception:      # noqa: BLE001
                pass
            self.lmp = None
        shutil.rmtree(self.dir, ignore_errors=True)


class RefScene:
    """The same interface on pybsem.dem.Scene (numba backend)."""

    code = "reference"

    def __init__(self, shapes, parts, kn=KN, kt=0.0, mu=0.0, zeta=0.0, dt=1e-5,
                 dt_safety=None, alpha=0.0, walls=None, bar=None, box=None, skin=None,
                 rules="continuous"):
        from ..dem import Scene

        self.code = "reference" if rules == "continuous" else f"reference {rules}"
        self.shapes = list(shapes)
        self._warn = []
        kw = {} if dt_safety is None else {"dt_safety": dt_safety}
        try:
            self.s = Scene(self.shapes, [p["shape"] for p in parts],
                           [(p["x"], p["y"]) for p in parts], [p.get("theta", 0.0) for p in parts],
                           velocity=[(p.get("vx", 0.0), p.get("vy", 0.0)) for p in parts],
                           omega=[p.get("w", 0.0) for p in parts], kn=kn, kt=kt, mu=mu,
                           damp_normal=zeta, damp_local=alpha, density=RHO, walls=walls,
                           bar=bar, dt=dt, rules=rules, **kw)
        except ValueError as exc:
            raise SimError(str(exc)) from None
        self.dt = dt

    def _do(self, fn, *a):
        from ..dem import ContactError

        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            try:
                return fn(*a)
            except ContactError as exc:
                raise SimError(str(exc)) from None
            finally:
                self._warn += [str(x.message) for x in w]

    def run(self, n):
        self._do(self.s.run, int(n))

    def forces(self):
        r = self._do(self.s.compute_forces, False)
        return r.force.copy(), r.torque.copy()

    def set_atom(self, k, **kw):
        s = self.s
        if "x" in kw or "y" in kw:
            p = s.positions.copy()
            p[k, 0] = kw.get("x", p[k, 0])
            p[k, 1] = kw.get("y", p[k, 1])
            s.positions = p
        if "theta" in kw:
            t = s.theta.copy()
            t[k] = kw["theta"]
            s.theta = t
        if "vx" in kw or "vy" in kw:
            v = s.velocity.copy()
            v[k, 0] = kw.get("vx", v[k, 0])
            v[k, 1] = kw.get("vy", v[k, 1])
            s.velocity = v
        if "w" in kw:
            w = s.omega.copy()
            w[k] = kw["w"]
            s.omega = w

    def state(self):
        s = self.s
        r = s.result()
        return dict(pos=s.positions.copy(), vel=s.velocity.copy(), omega=s.omega.copy(),
                    f=r.force.copy(), torque=r.torque.copy(), theta=s.theta.copy(),
                    mass=s.mass.copy())

    def energy(self):
        return float(self.s.energy())

    def warnings(self):
        return list(self._warn)

    def close(self):
        pass


def codes(include_v1=False):
    """The drivers to measure: the plugin (if it loads), the reference (and v1)."""
    out = []
    if plugin_available() is None:
        out.append(("plugin", PluginScene, {}))
    out.append(("reference", RefScene, {}))
    if include_v1:
        out.append(("reference v1", RefScene, {"rules": "v1"}))
    return out


def _open(cls, shapes, parts, extra, **kw):
    kw = dict(kw)
    kw.update(extra)
    return cls(shapes, parts, **kw)


def _g(x, p=3):
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if not np.isfinite(x):
        return "NaN" if np.isnan(x) else str(x)
    return f"{x:.{p}g}"


def _slope(dts, errs):
    d, e = np.log(np.asarray(dts, float)), np.log(np.maximum(np.asarray(errs, float), 1e-300))
    return float(np.polyfit(d, e, 1)[0])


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
    sc = _open(cls, shapes, parts, extra, kn=kn, zeta=zeta, dt=dt, dt_safety=dt_safety,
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
                    outcome = f"blows up: energy x{_g(gmax)}"
                elif gmax > 1.05 or gmin < 0.95:
                    outcome = f"inaccurate: E1/E0 {_g(gmin)} ... {_g(gmax)}"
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
        self.sc = _open(cls, self.shapes, parts, extra, kn=KN, zeta=zeta, dt=dt,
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
                             errors=" / ".join(_g(e, 2) for e in err),
                             ratios=" / ".join(_g(x, 3) for x in ratios),
                             order=_slope(dts[-3:], err[-3:]),
                             energy_errors=(" / ".join(_g(e, 2) for e in eerr) if not zeta
                                            else "(dissipative)")))
    return dict(name="dt", rows=rows, curves=curves, dts=list(dts), phases=phases,
                durations=durations)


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
    from ..dem import Scene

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
                    sc = _open(cls, shapes, parts, extra, kn=KN, dt=dt,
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
            sc = _open(cls, shapes, parts, extra, kn=KN)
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
        sc = _open(cls, shapes, parts, extra, kn=KN)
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
                sc = _open(cls, shapes, parts, extra, kn=KN)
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
                    sc = _open(cls, [shp], parts, extra, kn=kn, dt=dt, box=(-half, half, -1.0, 1.0))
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


# ------------------------------------------------------------------------------------------
# case: steps to the quasi-static criteria
# ------------------------------------------------------------------------------------------

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

QS_VARIANTS = (  # damp_local, damp_normal, damp_viscous (1/s)
    (0.7, 0.3, 50.0), (0.7, 0.3, 20.0), (0.7, 0.3, 0.0), (0.7, 0.0, 50.0), (0.0, 0.3, 50.0),
    (0.0, 0.3, 0.0), (0.0, 0.0, 50.0))


def uniaxial_drag_keyword():
    """How inputs/uniaxial.in applies its variable gamma: 'damp_viscous' (fix bsem/nve2d,
    a rate in 1/s) or 'fix viscous' (N s/m)."""
    try:
        with open(os.path.join(REPO, "inputs", "uniaxial.in")) as fh:
            text = fh.read()
    except OSError:
        return None
    return "damp_viscous" if "damp_viscous ${gamma}" in text else "fix viscous"


def _lmp_uniaxial(alpha, zeta, gamma, nx, maxsteps, shape, workdir, timeout=600):
    import subprocess
    import sys

    from ..lammps_plugin import plugin_path

    inp = os.path.join(REPO, "inputs", "uniaxial.in")
    shapes = os.path.join(REPO, "inputs", "shapes.txt")
    if not os.path.isfile(inp):
        raise FileNotFoundError(inp)
    import lammps

    lmp = os.path.join(os.path.dirname(lammps.__file__), "lmp")
    with open(os.path.join(workdir, "in.qs"), "w") as fh:
        fh.write(f"plugin load {plugin_path()}\ninclude {inp}\n")
    env = {k: v for k, v in os.environ.items() if k != "LAMMPS_PLUGIN_PATH"}
    env["LAMMPS_PLUGIN_PATH"] = ""
    env["OMP_NUM_THREADS"] = "1"
    env["LD_LIBRARY_PATH"] = os.path.join(sys.prefix, "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    cmd = [lmp, "-in", "in.qs", "-log", "none", "-nocite", "-var", "shape", shape,
           "-var", "nx", str(nx), "-var", "alpha", str(alpha), "-var", "zeta", str(zeta),
           "-var", "gamma", str(gamma),
           "-var", "maxsteps", str(maxsteps), "-var", "shapes", shapes,
           "-var", "out", os.path.join(workdir, "out")]
    t = time.time()
    out = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True,
                         timeout=timeout)
    wall = time.time() - t
    text = out.stdout + out.stderr
    m = re.search(r"uniaxial.in: shape \S+, step (\d+), time \S+ s, quasi-static (\d)", text)
    if out.returncode != 0 or m is None:
        tail = [ln for ln in text.splitlines() if "ERROR" in ln]
        raise SimError(tail[0] if tail else text[-500:])
    return int(m.group(1)), m.group(2) == "1", wall


def case_quasistatic(variants=QS_VARIANTS, nx=4, maxsteps=100000, shape="octagon",
                     reference=True):
    """Steps to the quasi-static criteria (contract 7 defaults, checked every 100 steps in
    the plugin's input, every 1000 in the reference) of 4 x 3 octagons under the bar."""
    rows = []
    kw = uniaxial_drag_keyword()
    if plugin_available() is None and kw is not None:
        d = tempfile.mkdtemp(prefix="bsem_qs_")
        try:
            for alpha, zeta, gamma in variants:
                drag = (f"damp_viscous {gamma:g} /s" if kw == "damp_viscous" else
                        f"fix viscous {gamma:g} N s/m")
                row = dict(code="plugin (inputs/uniaxial.in)", damp_local=alpha, damp_normal=zeta,
                           drag=drag)
                try:
                    steps, ok, wall = _lmp_uniaxial(alpha, zeta, gamma, nx, maxsteps, shape, d)
                    row.update(steps=steps if ok else f"no ({maxsteps})", wall_s=wall)
                except SimError as exc:
                    row.update(steps="error: " + _clean(str(exc)), wall_s="")
                rows.append(row)
        finally:
            shutil.rmtree(d, ignore_errors=True)
    if reference:
        from ..dem import run_to_quasistatic, uniaxial_scene

        for alpha, zeta, gamma in variants:
            sc = uniaxial_scene(OCTAGON, n_per_layer=nx, layers=3, seed=1, damp_local=alpha,
                                damp_normal=zeta, damp_viscous=gamma)
            t = time.time()
            r = run_to_quasistatic(sc, max_steps=maxsteps, check_every=1000)
            rows.append(dict(code="reference (uniaxial_scene, seed 1)", damp_local=alpha,
                             damp_normal=zeta, drag=f"damp_viscous {gamma:g} /s",
                             steps=r.steps if r.reached else f"no ({maxsteps})",
                             wall_s=time.time() - t))
    return dict(name="quasistatic", rows=rows, nx=nx, maxsteps=maxsteps)


# ------------------------------------------------------------------------------------------
# driver, figures, markdown
# ------------------------------------------------------------------------------------------

FUNCS = {"kn": case_kn, "dt": case_dt, "mass": case_mass, "parallel": case_parallel,
         "corner": case_corner, "overlap": case_overlap, "fast": case_fast,
         "quasistatic": case_quasistatic}

QUICK = {"kn": dict(kns=(1e6, 1e8, 1e10, 1e11), phases=2), "dt": dict(dts=(2e-6, 1e-6, 5e-7), phases=4, durations=2),
         "mass": dict(factors=(0.2, 0.5, 0.8), steps=1000), "corner": dict(n=61),
         "fast": dict(vdt_a=(0.3, 2.0, 100.0)),
         "quasistatic": dict(variants=((0.7, 0.3, 50.0),), maxsteps=40000)}


def _selftest(mode="ok"):
    """For the tests of the isolation harness: 'ok', 'hang', 'crash', 'raise'."""
    if mode == "hang":
        time.sleep(3600)
    if mode == "crash":
        os._exit(3)
    if mode == "raise":
        raise RuntimeError("selftest")
    return dict(name="_selftest", rows=[])


FUNCS["_selftest"] = _selftest


def _child(name, kwargs, q):
    try:
        q.put(("ok", FUNCS[name](**kwargs)))
    except BaseException as exc:      # noqa: BLE001
        import traceback

        q.put(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()[-1500:]}"))


def run_isolated(name, kwargs, timeout):
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(name, kwargs, q))
    p.start()
    t0 = time.time()
    res = None
    while time.time() - t0 < timeout:
        try:
            res = q.get(timeout=1.0)
            break
        except Exception:      # noqa: BLE001
            if not p.is_alive():
                break
    if res is None and p.is_alive():
        p.kill()
        p.join()
        return dict(name=name, failed=f"timeout after {timeout:.0f} s (a hang)")
    p.join(timeout=30)
    if p.is_alive():      # a result was sent but the process does not end
        p.kill()
        p.join()
    if res is None:
        return dict(name=name, failed=f"the process died (exit code {p.exitcode}: a crash)")
    if res[0] == "error":
        return dict(name=name, failed=res[1])
    return res[1]


def write_csv(path, results):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "row"])
        for r in results:
            for row in r.get("rows", []):
                w.writerow([r["name"], "; ".join(f"{k}={_g(v, 6) if isinstance(v, float) else v}"
                                                  for k, v in row.items())])
            if r.get("failed"):
                w.writerow([r["name"], "FAILED: " + r["failed"]])


def figures(results, figdir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    by = {r["name"]: r for r in results}
    if "corner" in by and by["corner"].get("curves"):
        r = by["corner"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        styles = {"plugin": ("k", "-", 3.0), "reference": ("tab:blue", "--", 1.5),
                  "reference v1": ("tab:red", ":", 1.5)}
        for c in r["curves"]:
            col, ls, lw = styles.get(c["code"], ("gray", "-", 1))
            x = np.array(c["x"]) * 1e3
            ax[0].plot(x, np.array(c["fy"]) / 1e3, color=col, ls=ls, lw=lw, label=c["code"])
            ax[1].plot(x, np.array(c["fx"]) / 1e3, color=col, ls=ls, lw=lw, label=c["code"])
        for a_, t in zip(ax, ("F_y on the diamond (kN)", "F_x on the diamond (kN)")):
            a_.set_xlabel("vertex position past the corner, x - H (mm)")
            a_.set_ylabel(t)
            a_.axvline(0, color="0.8", lw=0.8)
            a_.legend()
        fig.suptitle(f"A vertex sliding over a corner (overlap {r['delta0'] * 1e3:g} mm with the face)")
        fig.tight_layout()
        p = os.path.join(figdir, "stability_dem_corner.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    if "dt" in by and by["dt"].get("curves"):
        r = by["dt"]
        fig, ax = plt.subplots(figsize=(7, 4.8))
        labels = sorted({c["label"] for c in r["curves"]}, key=lambda l: [x["label"] for x in r["curves"]].index(l))
        colors = dict(zip(labels, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")))
        for c in r["curves"]:
            plug = c["code"] == "plugin"
            ax.loglog(c["dts"], c["err"], marker="o" if plug else "x", ls="-" if plug else "--",
                      color=colors[c["label"]], ms=7 if plug else 6, lw=2.2 if plug else 1.0,
                      label=f"{c['code']}: {c['label']} ({c['measure']})")
        d = np.array(r["dts"])
        ax.loglog(d, 1e-2 * (d / d[0]) ** 2, color="0.6", lw=0.8, label="slope 2")
        ax.loglog(d, 3e-2 * (d / d[0]), color="0.6", lw=0.8, ls=":", label="slope 1")
        from matplotlib.ticker import NullFormatter

        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("dt (s)")
        ax.set_ylabel("relative error after the collision")
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = os.path.join(figdir, "stability_dem_dt.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out


def run(out="docs", quick=False, cases=None, log=print, isolate=True, timeout=900):
    """Measure the cases, write OUT/figures/stability_dem_rows.csv, the figures, and the ## DEM
    section of OUT/stability.md. Returns the list of case results."""
    cases = list(cases or CASES)
    unknown = set(cases) - set(CASES)
    if unknown:
        raise ValueError(f"unknown DEM stability cases {sorted(unknown)} (known: {', '.join(CASES)})")
    missing = plugin_available()
    if missing:
        log(f"stability --part dem: the plugin is not available ({missing}); the plugin rows "
            "are left out")
    figdir = os.path.join(out, "figures")
    os.makedirs(figdir, exist_ok=True)
    results = []
    for name in cases:
        kw = QUICK.get(name, {}) if quick else {}
        t = time.time()
        log(f"stability dem: {name} ...")
        r = run_isolated(name, kw, timeout) if isolate else FUNCS[name](**kw)
        r["seconds"] = time.time() - t
        log(f"stability dem: {name} done in {r['seconds']:.1f} s" +
            (f" FAILED: {r['failed']}" if r.get("failed") else ""))
        results.append(r)
    write_csv(os.path.join(figdir, "stability_dem_rows.csv"), results)
    figs = figures(results, figdir)
    section = markdown(results, figs, out, plugin_missing=missing)
    write_section(os.path.join(out, "stability.md"), section)
    log(f"wrote {os.path.join(out, 'stability.md')} (## DEM)")
    return results


# ------------------------------------------------------------------------------------------
# the markdown section
# ------------------------------------------------------------------------------------------

SECTION = "## DEM"


def _table(rows, cols, fmt=None, heads=None):
    fmt = fmt or {}
    heads = heads or {}
    out = ["| " + " | ".join(heads.get(c, c) for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            if isinstance(v, bool):
                v = "yes" if v else "**no**"
            elif isinstance(v, (float, np.floating)):
                v = fmt.get(c, "{:.3g}").format(float(v)) if np.isfinite(v) else (
                    "NaN" if np.isnan(v) else str(v))
            v = str(v).replace("|", "/").replace("\n", " ")
            cells.append(v)
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _short(msg, n=150):
    msg = re.sub(r"\s*\([^()]*\.cpp:\d+\)", "", str(msg))
    return msg if len(msg) <= n else msg[:n - 3] + "..."


def _merge(pairs):
    """[(code, text)] -> texts, 'plugin and reference: text' where the codes agree."""
    out, seen = [], {}
    for code, text in pairs:
        seen.setdefault(text, []).append(code)
    for text, cs in seen.items():
        out.append(f"{' and '.join(cs)}, {text}")
    return out


def _md_kn(r):
    rows = r["rows"]
    out, summ = [], []
    for code in sorted({x["code"] for x in rows}):
        for scene in ("disks", "polygons"):
            rs = [x for x in rows if x["code"] == code and x["scene"] == scene]
            if not rs:
                continue
            refused = [x["kn"] for x in rs if x["guard"].startswith("refused")]
            bad = [x["kn"] for x in rs if x["unguarded"] != "ok"]
            blow = [x["kn"] for x in rs if x["unguarded"].startswith(("blows", "error", "NaN"))]
            summ.append(dict(code=code, scene=scene, refused=min(refused) if refused else None,
                             bad=min(bad) if bad else None, blow=min(blow) if blow else None))
    tab = []
    for x in rows:
        g = x["guard"]
        tab.append(dict(x, guard=("refused" if g.startswith("refused") else g),
                        E=f"{_g(x['E1_E0_min'], 4)} ... {_g(x['E1_E0_max'], 4)}"))
    out.append(_table(tab, ["code", "scene", "kn", "omega_dt", "dt_limit", "guard", "E", "unguarded"],
                      {"kn": "{:.0e}", "omega_dt": "{:.3g}", "dt_limit": "{:.3g}"},
                      {"omega_dt": "omega dt", "dt_limit": "guard limit (s)",
                       "guard": "default guard (dt_safety 0.2)",
                       "E": "unguarded E1/E0 (min ... max over phases)",
                       "unguarded": "unguarded outcome"}))
    msgs = {}
    for x in rows:
        if x["guard"].startswith("refused") and x["code"] not in msgs:
            msgs[x["code"]] = x["guard"][len("refused: "):]
    out.append("")
    out.append("The guard's messages (first refusal):")
    out.append("")
    for c, m in msgs.items():
        out.append(f"- {c}: `{_short(m, 400)}`")
    lines = _merge([(s["code"], f"{s['scene']}: the guard refuses from kn = {_g(s['refused'])}; "
                     f"unguarded, the energy error exceeds 5 % from kn = {_g(s['bad'])} and "
                     f"the energy multiplies (x > 2) from kn = {_g(s['blow'])}") for s in summ])
    ok = all(s["refused"] is not None and (s["bad"] is None or s["refused"] <= s["bad"])
             for s in summ)
    return "\n".join(out), "; ".join(lines), ("ok: the guard refuses first" if ok else
                                              "**fix**: an unguarded failure below the guard")


def _md_dt(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "collision", "measure", "errors", "ratios", "order",
                         "energy_errors"],
                  {"order": "{:.2f}"},
                  {"errors": "error at dt = " + " / ".join(f"{d:g}" for d in r["dts"]) + " s",
                   "ratios": "ratios on halving", "order": "order (last 3 dt)",
                   "energy_errors": "energy error"})]
    out.append("")
    out.append("![error against dt](figures/stability_dem_dt.png)")
    summ = "; ".join(_merge([(x["code"], f"{x['collision']}: order {x['order']:.2f}")
                             for x in rows]))
    el = [x["order"] for x in rows if "elastic" in x["collision"]]
    dm = [x["order"] for x in rows if "damp" in x["collision"]]
    ok = all(1.8 < o < 2.2 for o in el) and all(0.8 < o < 1.4 for o in dm)
    verdict = ("ok: second order elastic, first order with the dashpot (its force jumps "
               "from 0 to c v_n at the first contact)" if ok else "**unexpected orders**")
    return "\n".join(out), summ, verdict


def _md_mass(r):
    rows = r["rows"]
    det = [dict(x, outcome=_short(x["outcome"], 110),
                v_growth=(x["v_growth"] if not str(x["outcome"]).startswith("error") or
                          x["v_growth"] > 0 else "")) for x in rows if x["factor"] != "summary"]
    out = [_table(det, ["scene", "code", "mass_ratio", "factor", "dt", "outcome", "v_growth",
                        "predicted"],
                  {"dt": "{:.3g}", "v_growth": "{:.3g}", "predicted": "{:.3f}",
                   "mass_ratio": "{:.0f}"},
                  {"factor": "f = dt / (2 sqrt(m_min/kn))", "v_growth": "max |v| / v_0",
                   "predicted": "predicted largest stable f"})]
    lines, silent = [], []
    for x in rows:
        if x["factor"] == "summary":
            lines.append((x["code"], f"{x['scene']}: {x['outcome']} (linearised "
                          f"prediction {x['predicted']:.3f}, guard 0.2)"))
    lines = _merge(lines)
    for x in det:
        if x["outcome"] == "unstable" and x["v_growth"] > 1e6:
            silent.append(f"{x['code']} {x['scene']} at f = {x['factor']}: |v| x {x['v_growth']:.2g}"
                          " with no error")
    preds = [x["predicted"] for x in rows if x["factor"] == "summary"]
    stable_guard = all(x["outcome"] == "stable" for x in det if x["factor"] == 0.2)
    verdict = (f"ok at the guard's dt (margin {min(preds) / 0.2:.2g} or more)" if stable_guard
               else "**unstable at the guard's dt**")
    if silent:
        verdict += "; above it (dt_safety raised) **silent growth in " + \
            ", ".join(sorted({s.split(' at ')[0] for s in silent})) + "** (fix 2)"
    return "\n".join(out), "; ".join(lines), verdict, silent


def _md_parallel(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "layout", "angle", "Fx", "Fy", "torque", "dF", "dF_bound",
                         "dtorque", "dtorque_bound", "continuous"],
                  {"angle": "{:g}", "Fx": "{:.6g}", "Fy": "{:.7g}", "torque": "{:.6g}",
                   "dF": "{:.3g}", "dF_bound": "{:.3g}", "dtorque": "{:.3g}",
                   "dtorque_bound": "{:.3g}"},
                  {"angle": "angle (rad)", "Fx": "Fx on B (N)", "Fy": "Fy on B (N)",
                   "torque": "torque on B (N m)", "dF": "abs(F - F(0))",
                   "dF_bound": "bound 4 kn (H+a) abs(angle)", "dtorque": "abs(tau - tau(0))",
                   "dtorque_bound": "bound", "continuous": "within bound"})]
    bad = sorted({(x["code"], x["layout"]) for x in rows if not x["continuous"]})
    summ = ("within the Lipschitz bound at every angle for " +
            ", ".join(sorted({x["code"] for x in rows} - {b[0] for b in bad})))
    if bad:
        summ += "; jumps (outside the bound at 1e-6 rad): " + ", ".join(f"{c} {l}" for c, l in bad)
    plug_bad = [b for b in bad if b[0] == "plugin"]
    ref_bad = [b for b in bad if b[0] == "reference"]
    verdict = "ok (plugin and reference)" if not plug_bad and not ref_bad else "**fix**: jumps"
    if any(b[0] == "reference v1" for b in bad):
        verdict += "; v1 jumps at aligned corners (why v2)"
    return "\n".join(out), summ, verdict


def _md_corner(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "max_force", "max_step_dF", "step", "max_dF_per_kn_step",
                         "jump_at_corner", "jump_over_kn_delta"],
                  {"max_force": "{:.4g}", "max_step_dF": "{:.4g}", "step": "{:.3g}",
                   "max_dF_per_kn_step": "{:.3g}", "jump_at_corner": "{:.3g}",
                   "jump_over_kn_delta": "{:.3g}"},
                  {"max_force": "max abs(F) (N)", "max_step_dF": "max abs(dF) between samples (N)",
                   "step": "sample step (m)", "max_dF_per_kn_step": "max abs(dF) / (kn step)",
                   "jump_at_corner": "abs(F(+1e-9 m) - F(-1e-9 m)) at the corner (N)",
                   "jump_over_kn_delta": "jump / (kn delta0)"})]
    out.append("")
    out.append("![force along the path over the corner](figures/stability_dem_corner.png)")
    summ = "; ".join(f"{x['code']}: jump at the corner {x['jump_at_corner']:.3g} N "
                     f"({x['jump_over_kn_delta']:.2g} kn delta0)" for x in rows)
    pl = [x for x in rows if x["code"] in ("plugin", "reference")]
    ok = all(x["jump_over_kn_delta"] < 1e-3 for x in pl)
    verdict = ("ok: continuous (v2) in the plugin and the reference; v1 jumps by kn delta0"
               if ok else "**fix**: the force jumps")
    return "\n".join(out), summ, verdict


def _md_overlap(r):
    rows = [dict(x, message=_short(x["message"], 220)) for x in r["rows"]]
    out = [_table(rows, ["code", "delta_a", "outcome", "Fy_over_2kn_delta", "message"],
                  {"delta_a": "{:g}", "Fy_over_2kn_delta": "{:.12g}"},
                  {"delta_a": "delta / a", "Fy_over_2kn_delta": "Fy / (2 kn delta)"})]
    nan = [x for x in r["rows"] if x["outcome"] == "NaN"]
    first_warn = {}
    first_err = {}
    for x in r["rows"]:
        if x["outcome"] == "warning":
            first_warn.setdefault(x["code"], x["delta_a"])
        if x["outcome"] == "error":
            first_err.setdefault(x["code"], x["delta_a"])
    summ = "; ".join(_merge([(c, f"exact kn delta up to the core, the warning from delta/a = "
                                 f"{first_warn.get(c)}, the core error from {first_err.get(c)}")
                             for c in sorted({x['code'] for x in r['rows']})]))
    verdict = "ok: warning, then the documented error; no NaN" if not nan else "**NaN**"
    return "\n".join(out), summ, verdict


def _md_fast(r):
    rows = [dict(x, message=_short(x["message"], 160)) for x in r["rows"]]
    out = [_table(rows, ["code", "scene", "vdt_over_a", "v", "predicted_delta_a", "outcome",
                         "warned_delta_a", "E1_E0", "message"],
                  {"vdt_over_a": "{:g}", "v": "{:g}", "predicted_delta_a": "{:.3g}",
                   "warned_delta_a": "{:.3g}", "E1_E0": "{:.4g}"},
                  {"vdt_over_a": "v dt / a", "v": "v_rel (m/s)",
                   "predicted_delta_a": "predicted max delta/a", "warned_delta_a":
                   "largest delta/a (warning)", "E1_E0": "E1/E0"})]
    silent = [x for x in r["rows"] if "silent" in x["outcome"]]
    warned_through = [x for x in r["rows"] if x["outcome"] == "tunnelled, warning"]
    parts = []
    for code in sorted({x["code"] for x in r["rows"]}):
        for scene in ("octagons", "disks"):
            s = [x for x in silent if x["code"] == code and x["scene"] == scene]
            w = [x for x in warned_through if x["code"] == code and x["scene"] == scene]
            if s or w:
                parts.append(f"{code} {scene}: through each other with only the warning from "
                             f"v dt/a = {min(x['vdt_over_a'] for x in w):g}" if w else
                             f"{code} {scene}: ")
                if s:
                    parts[-1] += (("; " if w else "") + "silently from v dt/a = "
                                  f"{min(x['vdt_over_a'] for x in s):g}")
    summ = "; ".join(parts) or "no tunnelling"
    clear = all(x["outcome"] in ("ok", "warning", "error") for x in r["rows"])
    verdict = ("**fix** (silent tunnelling; disks pass through each other with a warning "
               "only): a per-step displacement check (fix 1)" if silent or warned_through else
               "ok: every failure is a clear error (the per-step displacement check, the "
               "disk-in-disk and core errors of contract 6)" if clear else "ok")
    return "\n".join(out), summ, verdict


def _md_qs(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "damp_local", "damp_normal", "drag", "steps", "wall_s"],
                  {"wall_s": "{:.1f}"}, {"wall_s": "wall time (s)"})]
    parts = []
    for code in dict.fromkeys(x["code"] for x in rows):
        rs = [x for x in rows if x["code"] == code]
        parts.append(f"{code.split(' ')[0]}: " + ", ".join(
            f"{x['damp_local']:g}/{x['damp_normal']:g}/{x['drag'].split()[1]} "
            f"{str(x['steps']).replace(' (', ' in ').rstrip(')')}" for x in rs))
    summ = "damp_local/damp_normal/damp_viscous -> steps; " + "; ".join(parts)
    nodrag = [x for x in rows if x["drag"].split()[1] == "0" and str(x["steps"]).startswith("no")]
    err = [x for x in rows if str(x["steps"]).startswith("error")]
    verdict = ("**error**" if err else
               "ok; without damp_viscous not always reached (particles without contacts keep "
               "moving, `reference-dem.md`)" if nodrag else "ok") if rows else "not run"
    return "\n".join(out), summ, verdict


TITLES = {
    "kn": "kn from 1e6 to 1e11 N/m at dt = 1e-5 s",
    "dt": "Time-step sweep: the order of a collision's error",
    "mass": "Mass ratio 1:1000 between neighbours",
    "parallel": "Near-parallel edges",
    "corner": "A vertex crossing a corner",
    "overlap": "Overlaps approaching the sphero-radius",
    "fast": "A fast particle (v dt comparable to a)",
    "quasistatic": "Steps to the quasi-static criteria against the damping",
}

INTRO = {
    "kn": "Two collisions at a closing speed of 1 m/s, frictionless, undamped: two disks "
          "(R = 2 cm, 3.14 kg) head-on, and a diamond's vertex onto a square's face (squares of "
          "2 cm core, a = 1 mm, 1.21 kg; the diamond spinning at 5 rad/s). `guard`: a run with "
          "the default `dt_safety 0.2`; `unguarded`: `dt_safety 1e6`, the largest and smallest "
          "E1/E0 (energy after / before the collision) over 4 impact phases. omega dt = "
          "sqrt(2 kn / m) dt; the Verlet limit of one spring is omega dt = 2, the guard's "
          "0.2 * 2 sqrt(m_min / kn) is omega dt = 0.57 for two equal bodies.",
    "dt": "The same collisions (and one 3 mm off the centres, where both bodies start "
          "rotating; and disks with `damp_normal 0.3`), dt halved from 8e-6 s (the guard's limit "
          "is 1.8e-5 s for the squares). Disks: the relative rebound speed against the exact one "
          "(the elastic speed, or the clamped spring-dashpot's, solved in closed form); polygons: "
          "the energy after the collision against the energy before (exact for frictionless, "
          "undamped contacts). Each error is the largest over a 2-D phase ensemble "
          "(8 entry phases x 4 exit phases, see `case_dt`): with a single run the entry and exit "
          "kinks' errors add or cancel with frac(T_c / dt), and the ratios scatter from 0.3 to 60.",
    "mass": "A light particle on the floor wall, a heavy one on it (1000 times its mass), the "
            "bar on top pushing with 2 kN; static equilibrium, frictionless, undamped; the "
            "light one is given 1 mm/s (and 1 rad/s for the square) and the run lasts 3000 "
            "steps. Disks: R = 2 cm on R = 0.63 mm; squares: 3.3 cm core (a = 1 mm) on "
            "0.92 mm (a = 0.1 mm). dt = f * 2 sqrt(m_min / kn): f = 0.2 is the guard's dt (it "
            "uses m_min); above it `dt_safety` is raised to f. 'unstable': the light one's "
            "|v| grew more than 100 times. The prediction is 1 / (omega_max sqrt(m_min / kn)), "
            "omega_max^2 the largest eigenvalue of M^-1 K of the light particle's three degrees "
            "of freedom, K by central differences of the reference forces.",
    "parallel": "Square B above square A (2 cm cores, a = 1 mm), faces overlapping by "
                "delta0 = 0.1 mm, B rotated by the angle about its centre; static force "
                "evaluations (`run 0`). 'offset': B shifted by half a side (a vertex of each on "
                "the other's face: two vertex-edge contacts); 'aligned': corners above corners "
                "(the mutual vertex-vertex state at angle 0). The bound is the Lipschitz "
                "constant of the overlaps (each contact's delta moves by at most (H + a) "
                "abs(angle)) for up to 4 contacts.",
    "parallel_after": "",
    "corner": "A diamond's bottom vertex slides at a fixed height over square A's top-right "
              "corner (overlap delta0 = 0.5 mm with the face; x - H from -3 to 3 mm, 241 static "
              "evaluations), in the plugin, the reference (contract v2) and the reference with "
              "`rules=\"v1\"`.",
    "overlap": "Square B above A, offset by half a side (two vertex-edge contacts of overlap "
               "delta each, both a = 1 mm): a static evaluation at each delta/a. delta = 2a "
               "puts B's vertex on A's core (floating point puts it just inside).",
    "fast": "Two octagons (the paper's shape, a = 1 mm, 3.14 kg) closing head-on (a vertex onto "
            "a face through both centres), and two disks (a = R = 2 cm), kn = 6e8, dt = 1e-5 s "
            "(the guard allows up to 2.9e-5 s), from a gap of v dt / 2, at relative speeds v with "
            "v dt / a from 0.1 to 300. Predicted largest overlap v sqrt(m_eff / kn) (energy "
            "balance). 'tunnelled': B ends on A's far side.",
    "quasistatic": "Steps until every particle (and the bar) meets contract 7's criteria, 4 x 3 "
                   "octagons under the bar (-2e5 N): the plugin runs `inputs/uniaxial.in` "
                   "(`-var nx 4 -var alpha .. -var zeta .. -var gamma ..`, hex layout, checks every "
                   "100 steps), the reference `uniaxial_scene(octagon, 4, 3, seed=1)` (staggered, "
                   "checks every 1000 steps); the two layouts and orientations differ, so compare "
                   "columns, not codes. Cap: 1e5 steps.",
}


def machine_line(plugin_missing):
    import platform
    import subprocess

    try:
        rev = subprocess.run(["git", "-C", REPO, "log", "-1", "--format=%h", "--", "lammps_plugin"],
                             capture_output=True, text=True, timeout=10).stdout.strip()
    except Exception:      # noqa: BLE001
        rev = ""
    if plugin_missing:
        plug = f"plugin not available ({plugin_missing})"
    else:
        from ..lammps_plugin import plugin_path

        info = ""
        try:
            from ..lammps_plugin import open_lammps

            with tempfile.TemporaryDirectory() as d:
                scr = os.path.join(d, "screen.txt")
                lmp = open_lammps(["-log", "none", "-screen", scr, "-nocite"])
                lmp.command("bsem_info")
                lmp.close()
                info = [ln.strip() for ln in open(scr) if ln.startswith("pybsem LAMMPS plugin")][0]
        except Exception:      # noqa: BLE001
            pass
        where = ("`BSEM_PLUGIN`" if os.environ.get("BSEM_PLUGIN") else
                 f"`{os.path.basename(os.path.dirname(plugin_path()))}/bsemplugin.so`")
        plug = (f"{info or 'plugin'}, loaded from {where}"
                + (f" (the source tree's lammps_plugin/ last commit: {rev})" if rev else ""))
    return (f"{time.strftime('%Y-%m-%d', time.gmtime())}, {plug}, reference `pybsem.dem` (numba), "
            f"Python {platform.python_version()}, {os.cpu_count()} cores (shared)")


def markdown(results, figs, out="docs", plugin_missing=None):
    by = {r["name"]: r for r in results}
    md = {"kn": _md_kn, "dt": _md_dt, "mass": _md_mass, "parallel": _md_parallel,
          "corner": _md_corner, "overlap": _md_overlap, "fast": _md_fast, "quasistatic": _md_qs}
    parts = [SECTION + " (LAMMPS plugin and `pybsem.dem`)", "",
             "Measured by `PYTHONPATH=. python -m pybsem.validate stability --part dem --out docs` "
             "(`pybsem/validate/stability_dem.py`; set `BSEM_PLUGIN` to measure another build); "
             "every row is in `docs/figures/stability_dem_rows.csv`, and `tests/test_stability_dem.py` "
             "asserts each case at a smaller size. Each case runs in its own process with a "
             "timeout, so a crash or a hang would be recorded as such. The plugin is driven "
             "through the `lammps` Python module (`pybsem.lammps_plugin.open_lammps`), the "
             "quasi-static case through the wheel's `lmp` binary. Both codes follow contract v2 "
             "(`contact-model.md`); `reference v1` is `pybsem.dem.Scene(rules=\"v1\")`.",
             "", "Run: " + machine_line(plugin_missing) + ".", "",
             "Unless a case says otherwise: kn = 6e8 N/m, frictionless (so that the energy is "
             "conserved), density 2500 kg/m^3, thickness 1 m.", "",
             "### Summary", "", "| case | what happened | verdict |", "|---|---|---|"]
    details = []
    silent_mass = []
    for name in CASES:
        r = by.get(name)
        if r is None:
            continue
        if r.get("failed"):
            parts.append(f"| {TITLES[name]} | the case failed: {_short(r['failed'], 300)} | "
                         "**failed** |")
            details += ["", f"### {TITLES[name]}", "", "Failed: `" + _short(r["failed"], 600) + "`"]
            continue
        res = md[name](r)
        if name == "mass":
            table, summ, verdict, silent_mass = res
        else:
            table, summ, verdict = res
        parts.append(f"| {TITLES[name]} | {summ.replace('|', '/')} | {verdict} |")
        details += ["", f"### {TITLES[name]}", "", INTRO[name], "", table]
        if name == "mass" and silent_mass:
            details += ["", "Silent growth (no error, no NaN yet): " + "; ".join(silent_mass) + "."]
    parts += details
    parts += ["", "### Fixes proposed to the owners of the DEM codes", "", FIXES.strip(), ""]
    return "\n".join(parts)


FIXES = """
Status: fixes 1-5 are implemented in both codes (contract `contact-model.md` section 6,
`fix_bsem_nve2d.md`, `pair_bsem.md`); the tables above are measured with them. The text
below is the finding as it was measured before.

1. **A per-step displacement check** (`lammps_plugin/fix_bsem_nve2d.cpp`, and
   `pybsem/dem/scene.py` `Scene.step` for the reference; contract section 6). Neither code
   notices a particle that moves too far in one step. Octagons closing at v dt = 300 a
   (30 cm per step) jump over each other without a message, and so do disks from
   v dt = 10 a. Disks have no core, so no core error: from v dt = 0.5 a they pass through
   each other with only the overlap warning (table "A fast particle"). The time-step guard
   cannot see this, because it does not know the speeds. At the guard's dt
   (dt <= 0.4 sqrt(m_min / kn)) a head-on impact overlaps by
   v sqrt(m_eff / kn) >= v dt sqrt(m_eff / m_min) / 0.4 >= 1.77 v dt (m_eff >= m_min / 2),
   so v dt > 0.57 a always ends beyond the sphero-radius and v dt > 1.13 a in the core,
   whatever kn is. Proposal: after the drift of each step (`initial_integrate`; in the
   reference, inside the step kernel), compute `s_max = max_i (|v_i| + |omega_i| r_i) dt`,
   with r_i the bounding radius (two particles close by up to 2 s_max per step).
   - If `2 s_max > a_min / 2`, warn once per run: "fix bsem/nve2d: particle I moved S m in
     one step (|v| = V m/s): two particles can close by more than a_min/2 = X m per step,
     and an impact then overlaps beyond the sphero-radius; reduce the time step".
   - If `2 s_max > w_min / 2`, stop with the error "... moved S m in one step: particles can
     close by more than half the smallest particle width W m per step, so contacts can be
     missed (particles may pass through each other); reduce the time step". Here w_min is
     the smallest particle width: twice the core's inradius plus 2a, or 2R for a disk. Two
     particles can then never cross each
     other within one step unseen.
2. **A disk's or vertex's centre on the wrong side of a wall or of the bar**
   (`pybsem/dem/kernels.py` and `reference_numpy.py`, wall and bar detection; contract
   section 6). The plugin stops with "fix bsem/wall: the centre of particle I (x, y) is on
   the wrong side of the ylo wall at y = 0 at step N: it went through (time step too large
   or kn too small) or started there". The reference carries on: see "Silent growth" under
   the mass-ratio table (the light disk pushed through the floor, its speed multiplied
   without an error or a NaN, so far). Proposal: in both detections, treat a signed
   distance `d <= 0` from a wall or the bar as an error (in the reference, a `ContactError`
   in the plugin's words), and state it in contract 6 next to the core error. Only the
   plugin does this today.
3. **Disk-disk overlap beyond the smaller radius** (contract 6, both codes). Between two
   disks the 'vertex inside the core' error cannot fire (a disk's core is a point). When the
   centres cross, the normal flips and the disks pass through each other, warned only
   (E1/E0 in the fast-particle table). Proposal: make `delta > min(R1, R2)` between two
   disks an error, "the centre of disk I is inside disk J: time step too large or kn too
   small", since the smaller disk's centre is then inside the larger one. A disk's centre
   inside a polygon's core is already the core error.
4. **Documentation only** (`contact-model.md` 3 or `pair_bsem.md`). With `damp_normal > 0`
   a collision is first-order accurate in dt (table "Time-step sweep"): the dashpot force
   jumps from 0 to c |v_n| at the first contact. This is the model, not a bug, but users
   who halve dt to check convergence should know it.
5. **Documentation only** (`pair_bsem.md`, the `dt_safety` paragraph). The default 0.2
   leaves a margin of 2.5 (squares) to 3.5 (disks) below the measured Verlet limit of a
   light particle held between a heavy one and a wall (table "Mass ratio"). The limit
   depends on the lightest particle's contacts and shape, not only on m_min: the square's
   rotation lowers it from 0.71 to 0.49. A light polygon with more contacts has a stiffer
   fastest mode, which was not measured here. So `dt_safety` above about 0.4 is not safe
   with polygons.
"""


def write_section(path, section):
    """Replace the ``## DEM`` section of PATH (up to the next ``## `` heading or the end) by
    SECTION, or append it; the rest of the file is kept byte for byte."""
    text = open(path).read() if os.path.exists(path) else "# Stability matrix\n"
    lines = text.splitlines(keepends=True)
    start = None
    for i, ln in enumerate(lines):
        if ln.startswith(SECTION) and (len(ln) == len(SECTION) or ln[len(SECTION)] in " \n("):
            start = i
            break
    body = section.rstrip("\n") + "\n"
    if start is None:
        new = text.rstrip("\n") + "\n\n" + body
    else:
        end = len(lines)
        for j in range(start + 1, len(lines)):
            if lines[j].startswith("## "):
                end = j
                break
        tail = "".join(lines[end:])
        new = "".join(lines[:start]) + body + ("\n" + tail if tail else "")
    atomic_write_text(path, new)
