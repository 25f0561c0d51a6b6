"""The scenes of the DEM stability matrix: the shared material and shapes, and two drivers
with one interface, :class:`PluginScene` (LAMMPS with the plugin, through the ``lammps``
Python module) and :class:`RefScene` (``pybsem.dem.Scene``). A case opens a scene with
:func:`open_scene`, runs, sets atoms, reads forces, state, energy and warnings; an error of
either code becomes a :class:`SimError` with the message cleaned of source locations."""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import warnings

import numpy as np

from ... import lammps_input
from ...lammps_input import num
from ...shapes import disk, make_shape, regular_polygon, write_shape_file

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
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


def clean_message(msg):
    """The first line of a LAMMPS error without its "ERROR:" prefix and source location."""
    msg = str(msg).strip()
    msg = re.sub(r"^ERROR( on proc \d+)?: ", "", msg)
    msg = re.sub(r"\s*\([^()]*\.cpp:\d+\)", "", msg)
    return msg.splitlines()[0] if msg else msg


def plugin_available():
    try:
        from ...lammps_plugin import plugin_path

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
        from ...lammps_plugin import open_lammps

        self.shapes = list(shapes)
        self.dir = tempfile.mkdtemp(prefix="bsem_stab_")
        self.screen = os.path.join(self.dir, "screen.txt")
        write_shape_file(os.path.join(self.dir, "shapes.txt"), self.shapes)
        self.n = len(parts)
        self.shape_of = [p["shape"] for p in parts]
        self.lmp = open_lammps(["-log", "none", "-screen", self.screen, "-nocite"])
        text = lammps_input.preamble() + lammps_input.box(*box)
        for p in parts:
            text += f"create_atoms 1 single {num(float(p['x']))} {num(float(p['y']))} 0.0 units box\n"
        text += lammps_input.shape_fix(os.path.join(self.dir, "shapes.txt"), RHO)
        for k, p in enumerate(parts, start=1):
            text += (f"set atom {k} i_shape {p['shape'] + 1} d_theta {num(float(p.get('theta', 0.0)))}\n"
                     f"set atom {k} vx {num(float(p.get('vx', 0.0)))} vy {num(float(p.get('vy', 0.0)))} "
                     f"omega 0 0 {num(float(p.get('w', 0.0)))}\n")
        text += lammps_input.contact_model(kn=kn, kt=kt, mu=mu, damp_normal=zeta, dt=dt, skin=skin,
                                           damp_local=alpha, dt_safety=dt_safety)
        if walls:
            text += lammps_input.walls(**{k: float(v) for k, v in walls.items()})
        if bar:
            text += lammps_input.bar(y=float(bar["y"]), force=float(bar["force"]),
                                     mass=float(bar["mass"]), damping=float(bar.get("damping", 0.0)),
                                     velocity=float(bar.get("velocity", 0.0)))
        cmds = text.splitlines()
        self.dt = dt
        try:
            for c in cmds:
                self.lmp.command(c)
        except Exception as exc:      # noqa: BLE001
            self.close()
            raise SimError(clean_message(exc)) from None
        self._stepped = False

    def _cmd(self, c):
        try:
            self.lmp.command(c)
        except Exception as exc:      # noqa: BLE001
            raise SimError(clean_message(exc)) from None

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
        """LAMMPS' WARNING lines, without their source locations."""
        return [re.sub(r"\s*\([^()]*\.cpp:\d+\)", "", ln.strip())
                for ln in self.output().splitlines() if ln.startswith("WARNING")]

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
        from ...dem import Scene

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
        from ...dem import ContactError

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


def open_scene(cls, shapes, parts, extra, **kw):
    """A scene of driver class cls; ``extra`` (from :func:`codes`) overrides ``kw``."""
    kw = dict(kw)
    kw.update(extra)
    return cls(shapes, parts, **kw)


def fmt_g(x, p=3):
    """x in %g with p digits; a string as it is, None as an empty cell, NaN as "NaN"."""
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if not np.isfinite(x):
        return "NaN" if np.isnan(x) else str(x)
    return f"{x:.{p}g}"
