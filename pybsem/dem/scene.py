"""``Scene``: the reference 2D spheropolygon DEM (``docs/contact-model.md``, API in
``docs/reference-dem.md``)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..dump_format import WALL_IDS, WALL_NAMES
from ..shapes import Shape, make_shape
from . import kernels as K
from . import reference_numpy as R
from .geometry import KIND_EDGE, KIND_VERTEX, KIND_WALL
from .reference_numpy import ContactError

__all__ = ["Scene", "ForceResult", "ContactError", "WALL_IDS", "CONTACT_DTYPE", "shape_width"]

# WALL_IDS (pybsem.dump_format): a wall is the partner with a negative id, as in the dump;
# the kernels number the walls -WALL_IDS[name] (1 xlo .. 4 yhi, 5 the bar)
_WALL_GEOM = {"xlo": (0, 1.0), "xhi": (0, -1.0), "ylo": (1, 1.0), "yhi": (1, -1.0)}

#: one row per particle and contact (dump-format.md CONTACTS, plus xi, first, kind)
CONTACT_DTYPE = np.dtype([
    ("id", np.int64), ("partner", np.int64), ("px", np.float64), ("py", np.float64),
    ("fx", np.float64), ("fy", np.float64), ("role", "U7"), ("vertex", np.int64),
    ("edge", np.int64), ("delta", np.float64), ("xi", np.float64), ("first", np.bool_),
])

RULES = {"v1": K.RULES_V1, "continuous": K.RULES_CONTINUOUS}


@dataclass
class ForceResult:
    """What :meth:`Scene.compute_forces` returns.

    ``force`` (N, 2) and ``torque`` (N,) are the sums of the contact forces (undamped) on
    each particle, in the scene's particle order; ``bar_reaction`` the y force of the
    particles on the bar (positive: pushing it up); ``contacts`` a structured array of
    dtype ``CONTACT_DTYPE``, one row per particle and contact, sorted like the dump
    (id, partner, vertex, edge; ties: the row of the contact's vertex owner first).
    ``raw_int``/``raw_float`` are the kernel's per-contact arrays (see kernels.py)."""

    force: np.ndarray
    torque: np.ndarray
    bar_reaction: float
    contacts: np.ndarray
    raw_int: np.ndarray
    raw_float: np.ndarray
    n_large_overlap: int = 0


def shape_width(shape):
    """The particle width of contact-model.md section 6: w = 2 (c + a), c the distance from the
    centroid (the local origin) to the nearest edge line of the core, 0 for a disk and a
    two-vertex shape."""
    V = np.asarray(shape.vertices, np.float64)
    a = float(shape.sphero_radius)
    if V.shape[0] < 3:
        return 2.0 * a
    B = np.roll(V, -1, axis=0)
    e = B - V
    dist = (V[:, 0] * B[:, 1] - V[:, 1] * B[:, 0]) / np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    return 2.0 * (max(float(dist.min()), 0.0) + a)


def _as_shape(s, k):
    if isinstance(s, Shape):
        return s
    if isinstance(s, dict):
        return make_shape(s.get("name", f"shape{k + 1}"), s["vertices"], s["sphero_radius"])
    verts, a = s
    return make_shape(f"shape{k + 1}", verts, a)


class Scene:
    """A 2D packing of spheropolygons, walls and a loading bar (contact-model.md sections 1-7).

    See ``docs/reference-dem.md`` for every argument. ``shape_index`` is 0-based into
    ``shapes`` unless ``shape_base=1`` (the shape file / dump numbering)."""

    def __init__(self, shapes, shape_index, positions, theta, velocity=None, omega=None, ids=None,
                 kn=6e8, kt=1.2e7, mu=0.5, damp_normal=0.0, damp_local=0.0,
                 density=2500.0, thickness=1.0, walls=None, bar=None, dt=1e-5,
                 backend="numba", shape_base=0, mass=None, inertia=None, rules="continuous",
                 dt_safety=0.2, damp_viscous=0.0):
        self.shapes = [_as_shape(s, k) for k, s in enumerate(shapes)]
        S = len(self.shapes)
        shp = np.asarray(shape_index, dtype=np.int64).reshape(-1) - int(shape_base)
        if shp.size and (shp.min() < 0 or shp.max() >= S):
            raise ValueError(f"shape_index out of range 0..{S - 1} (shape_base={shape_base})")
        n = shp.shape[0]
        self.n = n
        self._shp = np.ascontiguousarray(shp)
        self._pos = np.ascontiguousarray(np.asarray(positions, dtype=np.float64).reshape(n, 2)).copy()
        self._theta = np.ascontiguousarray(np.broadcast_to(np.asarray(theta, np.float64), (n,))).copy()
        self._vel = (np.zeros((n, 2)) if velocity is None else
                     np.asarray(velocity, np.float64).reshape(n, 2).copy())
        self._omega = (np.zeros(n) if omega is None else
                       np.broadcast_to(np.asarray(omega, np.float64), (n,)).copy())
        self.ids = (np.arange(1, n + 1, dtype=np.int64) if ids is None else
                    np.asarray(ids, dtype=np.int64).reshape(n).copy())
        if n and (self.ids.min() < 1 or np.unique(self.ids).size != n):
            raise ValueError("ids must be unique positive integers")
        self._order = np.ascontiguousarray(np.argsort(self.ids, kind="stable")).astype(np.int64)
        self._index = {int(p): k for k, p in enumerate(self.ids)}
        # material
        self.kn, self.kt, self.mu = float(kn), float(kt), float(mu)
        self.damp_normal, self.damp_local = float(damp_normal), float(damp_local)
        self.damp_viscous = float(damp_viscous)
        self.density, self.thickness = float(density), float(thickness)
        self.dt = float(dt)
        if rules not in RULES:
            raise ValueError(f"rules must be one of {sorted(RULES)}, got {rules!r}")
        self.rules = rules
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.backend = backend
        # shapes packed
        nv = np.array([s.n_vertices for s in self.shapes], dtype=np.int64)
        self._s_nv = nv
        self._s_off = np.concatenate([[0], np.cumsum(nv)[:-1]]).astype(np.int64)
        self._s_verts = np.ascontiguousarray(np.vstack([s.vertices for s in self.shapes]), np.float64)
        self._s_a = np.array([s.sphero_radius for s in self.shapes], dtype=np.float64)
        self._s_rb = np.array([s.bounding_radius for s in self.shapes], dtype=np.float64)
        pnv = nv[shp]
        self._p_off = np.concatenate([[0], np.cumsum(pnv)[:-1]]).astype(np.int64) if n else \
            np.zeros(0, np.int64)
        self._gv = np.zeros((int(pnv.sum()), 2))
        self.is_disk = nv[shp] == 1
        # mass, inertia
        area = np.array([s.area for s in self.shapes])[shp]
        iu = np.array([s.inertia for s in self.shapes])[shp]
        self.mass = (self.density * self.thickness * area if mass is None else
                     np.broadcast_to(np.asarray(mass, np.float64), (n,)).copy())
        self.inertia = (self.mass * iu if inertia is None else
                        np.broadcast_to(np.asarray(inertia, np.float64), (n,)).copy())
        self.mass = np.ascontiguousarray(self.mass, np.float64)
        self.inertia = np.ascontiguousarray(self.inertia, np.float64)
        # walls
        self.walls = dict(walls or {})
        wl = []
        for name, c in self.walls.items():
            if name not in _WALL_GEOM:
                raise ValueError(f"unknown wall {name!r} (xlo, xhi, ylo, yhi; the bar is `bar=`)")
            axis, side = _WALL_GEOM[name]
            wl.append((-WALL_IDS[name], axis, float(c), side))
        wl.sort()
        self._walls = wl
        self._w_id = np.array([w[0] for w in wl], dtype=np.int64)
        self._w_axis = np.array([w[1] for w in wl], dtype=np.int64)
        self._w_pos = np.array([w[2] for w in wl], dtype=np.float64)
        self._w_side = np.array([w[3] for w in wl], dtype=np.float64)
        # bar: present, y, v, mass, applied force, damping, total force, reaction
        self._bar = np.zeros(8)
        if bar is not None:
            b = dict(bar)
            unknown = set(b) - {"y", "mass", "force", "damping", "velocity"}
            if unknown:
                raise ValueError(f"unknown bar keys {sorted(unknown)}")
            self._bar[:6] = [1.0, float(b["y"]), float(b.get("velocity", 0.0)), float(b["mass"]),
                             float(b.get("force", -2e5)), float(b.get("damping", 0.0))]
            if not self._bar[3] > 0:
                raise ValueError("bar mass must be > 0")
        # stable time step (contact-model.md section 6)
        self.dt_safety = float(dt_safety)
        if n:
            m_min = float(self.mass.min())
            lim = self.dt_safety * 2.0 * math.sqrt(m_min / self.kn)
            if self.dt > lim:
                raise ValueError(f"time step dt = {self.dt:g} s exceeds {self.dt_safety:g} * "
                                 f"2 sqrt(m_min / kn) = {lim:g} s (kn = {self.kn:g} N/m, m_min = "
                                 f"{m_min:g} kg)")
        # contact state
        self._h_keys = np.zeros(0, np.int64)
        self._h_xi = np.zeros(0, np.float64)
        self._ci = np.zeros((max(16, 4 * int(pnv.sum()) + 16), 6), np.int64)
        self._cf = np.zeros((self._ci.shape[0], 10), np.float64)
        self._nc = 0
        self._force = np.zeros((n, 2))
        self._torque = np.zeros(n)
        self._valid = False
        self._err = np.zeros(4, np.int64)
        self._stats = np.zeros(2)
        self._disp = np.zeros(12)
        self._w_min = min(shape_width(self.shapes[k]) for k in np.unique(shp)) if n else 0.0
        self.step_count = 0
        self.time = 0.0
        self.n_large_overlap = 0
        self.max_overlap_ratio = 0.0

    # ------------------------------------------------------------------ state access
    def _setter(name):  # noqa: N805
        def get(self):
            return getattr(self, name)

        def set_(self, value):
            arr = getattr(self, name)
            arr[...] = np.asarray(value, dtype=np.float64).reshape(arr.shape)
            self._valid = False
        return property(get, set_)

    positions = _setter("_pos")
    theta = _setter("_theta")
    velocity = _setter("_vel")
    omega = _setter("_omega")
    del _setter

    @property
    def bar_y(self):
        return float(self._bar[1]) if self._bar[0] else None

    @bar_y.setter
    def bar_y(self, y):
        self._bar[1] = float(y)
        self._valid = False

    @property
    def bar_velocity(self):
        return float(self._bar[2]) if self._bar[0] else None

    @bar_velocity.setter
    def bar_velocity(self, v):
        self._bar[2] = float(v)
        self._valid = False

    @property
    def has_bar(self):
        return bool(self._bar[0])

    @property
    def bar(self):
        """The bar as a dict (y, velocity, mass, force, damping), or None."""
        if not self._bar[0]:
            return None
        b = self._bar
        return dict(y=b[1], velocity=b[2], mass=b[3], force=b[4], damping=b[5])

    @property
    def force(self):
        """Contact forces (N, 2) of the last evaluation (undamped)."""
        self._ensure()
        return self._force.copy()

    @property
    def torque(self):
        self._ensure()
        return self._torque.copy()

    @property
    def a_min(self):
        return float(self._s_a[np.unique(self._shp)].min())

    @property
    def w_min(self):
        """The smallest particle width in use (contact-model.md section 6,
        :func:`shape_width`)."""
        return float(self._w_min)

    def index_of(self, particle_id):
        return self._index[int(particle_id)]

    def invalidate(self):
        """Mark the stored forces stale (call after changing state arrays in place)."""
        self._valid = False

    # ------------------------------------------------------------------ history
    def _decode(self, key):
        key = int(key)
        code = key & ((1 << 31) - 1)
        pair = key >> 31
        i, j = divmod(pair, self.n + 8)
        j -= 8
        return int(self.ids[i]), (int(j) if j < 0 else int(self.ids[j])), int(code)

    @property
    def history(self):
        """Tangential history {(first id, second id or wall id (negative), code): xi}.

        code = vertex v of the first particle (rules "continuous", and wall contacts);
        rules "v1": v * 65536 + (edge e: e; vertex w: 32768 + w) (contact-model.md section 2)."""
        return {self._decode(k): float(x) for k, x in zip(self._h_keys, self._h_xi)}

    @history.setter
    def history(self, hist):
        keys, xis = [], []
        n = self.n
        for (a, b, code), xi in dict(hist).items():
            i = self._index[int(a)]
            j = int(b) if int(b) < 0 else self._index[int(b)]
            keys.append(((i * (n + 8) + (j + 8)) << 31) + int(code))
            xis.append(float(xi))
        keys = np.array(keys, dtype=np.int64)
        order = np.argsort(keys)
        self._h_keys = np.ascontiguousarray(keys[order])
        self._h_xi = np.ascontiguousarray(np.array(xis, dtype=np.float64)[order])
        self._valid = False

    # ------------------------------------------------------------------ evaluation
    def _params(self):
        a_min = self.a_min if self.n else 0.0
        return np.array([self.kn, self.kt, self.mu, self.damp_normal, self.damp_local, self.dt,
                         self.damp_viscous, a_min, self._w_min])

    def _raise(self, step=None):
        """Raise the ContactError of ``self._err`` (contact-model.md section 6), at step
        ``step``."""
        code, v, i, j = (int(x) for x in self._err)
        self._err[:] = 0
        step = self.step_count if step is None else int(step)
        I = int(self.ids[i])
        if code == 3:
            J = int(self.ids[j])
            msg = f"the centre of disk {I} is inside disk {J}: time step too large or kn too small"
        elif code == 4:
            J = j
            name = WALL_NAMES[-v]        # v: the kernels' (positive) wall number
            if name == "bar":
                where, ax, c = "the bar", "y", float(self._bar[1])
            else:
                where, ax, c = f"the {name} wall", name[0], float(self.walls[name])
            x, y = (float(u) for u in self._pos[i])
            msg = (f"the centre of particle {I} ({x!r}, {y!r}) is on the wrong side of {where} "
                   f"at {ax} = {c!r} at step {step}: it went through (time step too large or kn "
                   f"too small) or started there")
        elif code == 5:
            J = -1
            d = self._disp[6:12]
            msg = self._disp_message(d, step, error=True)
        else:
            J = int(self.ids[j])
            what = "inside the core" if code == 1 else "on the core"
            msg = (f"vertex {v} of particle {I} {what} of particle {J}: time step too large "
                   f"or kn too small")
        raise ContactError(code, v, I, J, msg)

    def _disp_message(self, d, step, error):
        """The displacement warning or error of contact-model.md section 6 (d: a disp[0:6] or
        [6:12] row)."""
        i = int(d[2])
        v, w, s = float(d[3]), float(d[4]), float(d[5])
        r = float(self._s_rb[self._shp[i]])
        speed = v + w * r
        a_min, w_min = self.a_min, self._w_min
        dt_err = 0.25 * w_min / speed if speed > 0 else 0.0
        dt_warn = 0.25 * a_min / speed if speed > 0 else 0.0
        head = (f"particle {int(self.ids[i])} moves {s:.6g} m in one step at step {step} "
                f"(|v| = {v:.6g} m/s, |omega| = {w:.6g} rad/s, bounding radius {r:.6g} m, "
                f"dt = {self.dt:.6g} s)")
        if error:
            return (f"{head}: two such particles close by 2 s = {2 * s:.6g} m > w_min/2 = "
                    f"{0.5 * w_min:.6g} m per step and can pass through each other (w_min the "
                    f"narrowest particle width); reduce the timestep below {dt_err:.6g} s "
                    f"(below {dt_warn:.6g} s for overlaps under a_min)")
        return (f"{head}: 2 s = {2 * s:.6g} m > a_min/2 = {0.5 * a_min:.6g} m, so a collision "
                f"may overlap by more than the sphero-radius; reduce the timestep below "
                f"{dt_warn:.6g} s (warned once per run)")

    def _warn_displacement(self, step0):
        if self._disp[0]:
            d = self._disp[0:6]
            warnings.warn(self._disp_message(d, step0 + int(d[1]) + 1, error=False),
                          RuntimeWarning, stacklevel=3)
            self._disp[0] = 0.0

    def _evaluate(self, update, step=None):
        params = self._params()
        rules = RULES[self.rules]
        if self.backend == "numba":
            nc, ci, cf, hk, hx = K.evaluate_nb(
                self._pos, self._theta, self._vel, self._omega, self.mass, self.ids, self._order,
                self._shp, self._s_off, self._s_nv, self._s_verts, self._s_a, self._s_rb,
                self._p_off, self._gv, self._w_id, self._w_axis, self._w_pos, self._w_side,
                self._bar, params, rules, 1 if update else 0, self._h_keys, self._h_xi,
                self._ci, self._cf, self._force, self._torque, self._err, self._stats)
            if self._err[0]:
                self._raise(step)
            self._nc, self._ci, self._cf, self._h_keys, self._h_xi = nc, ci, cf, hk, hx
        else:
            hist = dict(zip(self._h_keys.tolist(), self._h_xi.tolist()))
            bar = self._bar if self._bar[0] else None
            try:
                ci, cf, f, t, reac, newh, st = R.evaluate_np(
                    self._pos, self._theta, self._vel, self._omega, self.mass, self.ids, self._shp,
                    self._s_off, self._s_nv, self._s_verts, self._s_a, self._s_rb, self._p_off,
                    self._walls, bar, params, rules, update, hist)
            except ContactError as e:
                self._err[:] = [e.code, e.vertex, e.i, e.j]
                self._raise(step)
            self._nc, self._ci, self._cf = ci.shape[0], ci, cf
            self._force[...] = f
            self._torque[...] = t
            self._bar[7] = reac
            self._bar[6] = self._bar[4] + self._bar[7] - self._bar[5] * self._bar[2]
            keys = np.array(sorted(newh), dtype=np.int64)
            self._h_keys = keys
            self._h_xi = np.array([newh[k] for k in keys.tolist()], dtype=np.float64)
            self._stats[0] += st[0]
            self._stats[1] = max(self._stats[1], st[1])
        self._valid = True

    def _ensure(self):
        if not self._valid:
            self.setup()

    def setup(self):
        """The force evaluation LAMMPS does at the start of a run: forces at the current
        state, history not advanced (xi += v_t dt skipped; new contacts start at 0,
        contacts not found are forgotten, the Coulomb clamp applies)."""
        self._evaluate(update=False)
        self._warn_overlaps()

    def compute_forces(self, update_history=True) -> ForceResult:
        """Evaluate every contact at the current state. With ``update_history`` (default,
        as at every time step) xi += v_t dt first; the stored forces are replaced."""
        self._evaluate(update=update_history)
        self._warn_overlaps()
        return self.result()

    def result(self) -> ForceResult:
        """The last evaluation as a :class:`ForceResult` (no new evaluation)."""
        self._ensure()
        nc = self._nc
        return ForceResult(force=self._force.copy(), torque=self._torque.copy(),
                           bar_reaction=float(self._bar[7]), contacts=self.contact_table(),
                           raw_int=self._ci[:nc].copy(), raw_float=self._cf[:nc].copy(),
                           n_large_overlap=int(self.n_large_overlap))

    def contact_table(self) -> np.ndarray:
        """The last evaluation's contacts, one row per particle and contact (dump order)."""
        self._ensure()
        nc = self._nc
        ci, cf = self._ci[:nc], self._cf[:nc]
        i, j, v, kind, f = ci[:, 0], ci[:, 1], ci[:, 2], ci[:, 3], ci[:, 4]
        wall = kind == KIND_WALL
        jj = np.where(wall, 0, j)
        r1 = np.zeros(nc, CONTACT_DTYPE)
        r1["id"] = self.ids[i]
        r1["partner"] = np.where(wall, j, self.ids[jj])
        r1["px"], r1["py"] = cf[:, 0], cf[:, 1]
        r1["fx"], r1["fy"] = cf[:, 8], cf[:, 9]
        r1["role"] = np.where(self.is_disk[i], "disk", "active")
        r1["vertex"] = v
        r1["edge"] = -1
        r1["delta"], r1["xi"] = cf[:, 4], cf[:, 5]
        r1["first"] = True
        r2 = r1.copy()
        r2["id"] = np.where(wall, 0, self.ids[jj])
        r2["partner"] = self.ids[i]
        r2["fx"], r2["fy"] = -cf[:, 8], -cf[:, 9]
        dj = self.is_disk[jj]
        r2["role"] = np.where(dj, "disk", np.where(kind == KIND_VERTEX, "active", "passive"))
        r2["vertex"] = np.where(dj, 0, np.where(kind == KIND_VERTEX, f, -1))
        r2["edge"] = np.where(dj | (kind != KIND_EDGE), -1, f)
        r2["first"] = False
        rows = np.stack([r1, r2], axis=1).reshape(-1)
        keep = np.stack([np.ones(nc, bool), ~wall], axis=1).reshape(-1)
        rows = rows[keep]
        order = np.lexsort((~rows["first"], rows["edge"], rows["vertex"], rows["partner"], rows["id"]))
        return rows[order]

    def _warn_overlaps(self):
        cnt, mx = int(self._stats[0]), float(self._stats[1])
        if cnt:
            self.n_large_overlap += cnt
            self.max_overlap_ratio = max(self.max_overlap_ratio, mx)
            warnings.warn(f"{cnt} contact evaluations with an overlap beyond the sphero-radius "
                          f"(largest delta/a = {mx:.3g})", RuntimeWarning, stacklevel=3)
            self._stats[:] = 0

    # ------------------------------------------------------------------ integration
    def step(self, n=1):
        """n velocity-Verlet steps (contact-model.md section 5), the bar included. Uses the forces
        of the last evaluation for the first half-kick (``setup()`` if there are none)."""
        n = int(n)
        self._ensure()
        if n <= 0:
            return
        # the displacement check (contact-model.md section 6) warns once per call, like once
        # per LAMMPS run
        self._disp[:] = 0.0
        step0 = self.step_count
        if self.backend == "numba":
            done, nc, ci, cf, hk, hx = K.run_steps_nb(
                n, self._pos, self._theta, self._vel, self._omega, self.mass, self.inertia,
                self.ids, self._order, self._shp, self._s_off, self._s_nv, self._s_verts,
                self._s_a, self._s_rb, self._p_off, self._gv, self._w_id, self._w_axis,
                self._w_pos, self._w_side, self._bar, self._params(), RULES[self.rules],
                self._h_keys, self._h_xi, self._ci, self._cf, self._force, self._torque,
                self._err, self._stats, self._disp)
            self._nc, self._ci, self._cf, self._h_keys, self._h_xi = nc, ci, cf, hk, hx
            self.step_count += done
            self.time += done * self.dt
            if self._err[0]:
                self._valid = False
                self._warn_displacement(step0)
                self._warn_overlaps()
                self._raise(self.step_count + 1)
        else:
            try:
                for k in range(n):
                    self._np_step(k)
            except ContactError:
                self._warn_displacement(step0)
                self._warn_overlaps()
                raise
        self._warn_displacement(step0)
        self._warn_overlaps()

    def _np_step(self, done=0):
        dt = self.dt
        hdt = 0.5 * dt
        al, ga = self.damp_local, self.damp_viscous
        b = self._bar
        m, inert = self.mass[:, None], self.inertia
        self._vel += hdt * R.damped(self._force, self._vel, al, ga, m) / m
        self._omega += hdt * R.damped(self._torque, self._omega, al, ga, inert) / inert
        self._pos += dt * self._vel
        self._theta += dt * self._omega
        if b[0]:
            b[2] += hdt * b[6] / b[3]
            b[1] += dt * b[2]
        try:
            R.displacement_check_np(self._vel, self._omega, self._s_rb[self._shp], dt,
                                    self.a_min, self._w_min, self._disp, done)
        except ContactError as e:
            self._valid = False
            self._err[:] = [e.code, e.vertex, e.i, e.j]
            self._raise(self.step_count + 1)
        try:
            self._evaluate(update=True, step=self.step_count + 1)
        except ContactError:
            self._valid = False
            raise
        self._vel += hdt * R.damped(self._force, self._vel, al, ga, m) / m
        self._omega += hdt * R.damped(self._torque, self._omega, al, ga, inert) / inert
        if b[0]:
            b[2] += hdt * b[6] / b[3]
        self.step_count += 1
        self.time += dt

    def run(self, n):
        """Like LAMMPS ``run n``: ``setup()`` then ``step(n)``."""
        self.setup()
        self.step(n)

    # ------------------------------------------------------------------ diagnostics
    def default_tolerances(self):
        """(e_f, e_tau, e_v, e_w) of contact-model.md section 7."""
        a = self.a_min
        return 1e-6 * a * self.kn, (1e-3 * a) ** 2 * self.kt, 1e-4, 1e-4

    def quasistatic(self, e_f=None, e_tau=None, e_v=1e-4, e_w=1e-4, include_bar=True):
        """(flag, max_F, max_tau, max_v, max_omega): paper eqs. 30-31 (contact-model.md section 7)
        on the undamped contact forces of the last evaluation and the current velocities;
        the maxima are over the particles. With a bar and ``include_bar`` (the proposal of
        docs/reference-dem.md), the flag also needs the bar at rest and balanced:
        ``|F_y + reaction| <= e_f`` and ``|v_bar| <= e_v`` (else a packing the bar has not
        reached yet is "quasi-static"); ``include_bar=False`` is section 7 literally."""
        self._ensure()
        d = self.default_tolerances()
        e_f = d[0] if e_f is None else float(e_f)
        e_tau = d[1] if e_tau is None else float(e_tau)
        if self.n == 0:
            return True, 0.0, 0.0, 0.0, 0.0
        mf = float(np.max(np.hypot(self._force[:, 0], self._force[:, 1])))
        mt = float(np.max(np.abs(self._torque)))
        mv = float(np.max(np.hypot(self._vel[:, 0], self._vel[:, 1])))
        mw = float(np.max(np.abs(self._omega)))
        flag = mf <= e_f and mt <= e_tau and mv <= e_v and mw <= e_w
        if include_bar and self._bar[0]:
            flag = flag and abs(self._bar[4] + self._bar[7]) <= e_f and abs(self._bar[2]) <= e_v
        return bool(flag), mf, mt, mv, mw

    def bar_balance(self):
        """(F_y + reaction, v_bar) of the bar (N, m/s), or None without a bar."""
        if not self._bar[0]:
            return None
        self._ensure()
        return float(self._bar[4] + self._bar[7]), float(self._bar[2])

    def energy(self, parts=False):
        """Kinetic (translational + rotational, + the bar's) + elastic (0.5 kn delta^2 per
        contact, + 0.5 kt xi^2 with friction) + the bar's load potential -F_y y_bar, at the
        current state and the last evaluation's contacts. ``parts=True``: a dict."""
        self._ensure()
        kin_t = 0.5 * float(np.sum(self.mass * np.sum(self._vel ** 2, axis=1)))
        kin_r = 0.5 * float(np.sum(self.inertia * self._omega ** 2))
        cf = self._cf[:self._nc]
        el_n = 0.5 * self.kn * float(np.sum(cf[:, 4] ** 2))
        fr = self.mu > 0 and self.kt > 0
        el_t = 0.5 * self.kt * float(np.sum(cf[:, 5] ** 2)) if fr else 0.0
        b = self._bar
        kin_b = float(0.5 * b[3] * b[2] ** 2) if b[0] else 0.0
        pot_b = float(-b[4] * b[1]) if b[0] else 0.0
        d = dict(kinetic_translation=kin_t, kinetic_rotation=kin_r, elastic_normal=el_n,
                 elastic_tangential=el_t, bar_kinetic=kin_b, bar_potential=pot_b)
        d["total"] = sum(d.values())
        return d if parts else d["total"]

    # ------------------------------------------------------------------ dumps
    def to_contact_dump(self, quasistatic=None):
        """The current state as a :class:`pybsem.dump.ContactDump`."""
        from ..dump import ContactDump

        self._ensure()
        qs = self.quasistatic() if quasistatic is None else quasistatic
        rows = self.contact_table()
        walls = {WALL_IDS[k]: (k, float(v)) for k, v in self.walls.items()}
        if self._bar[0]:
            walls[WALL_IDS["bar"]] = ("bar", float(self._bar[1]))
        particles = dict(id=self.ids, shape=self._shp + 1, x=self._pos[:, 0], y=self._pos[:, 1],
                         theta=self._theta, vx=self._vel[:, 0], vy=self._vel[:, 1],
                         omega=self._omega, fx=self._force[:, 0], fy=self._force[:, 1],
                         torque=self._torque, mass=self.mass, inertia=self.inertia)
        contacts = {k: rows[k] for k in ("id", "partner", "px", "py", "fx", "fy", "role",
                                         "vertex", "edge", "delta")}
        material = dict(kn=self.kn, kt=self.kt, mu=self.mu, damp_normal=self.damp_normal,
                        damp_local=self.damp_local, density=self.density,
                        thickness=self.thickness)
        if self.damp_viscous:
            material["damp_viscous"] = self.damp_viscous
        return ContactDump(shapes=self.shapes, particles=particles, contacts=contacts,
                           timestep=self.step_count, time=self.time, material=material,
                           quasistatic=dict(flag=int(qs[0]), max_force=qs[1], max_torque=qs[2],
                                            max_velocity=qs[3], max_omega=qs[4]),
                           walls=walls)

    def to_dump(self, path, quasistatic=None):
        """Write a contact dump (dump-format.md) of the current state with pybsem.dump."""
        from ..dump import write_dump

        write_dump(path, self.to_contact_dump(quasistatic))

    @classmethod
    def from_dump(cls, dump, bar=None, **kwargs):
        """A scene from a dump (path or ContactDump): shapes, particles, material, walls.
        The tangential history is not in a dump (it starts empty). The bar's position is
        taken from the dump; pass ``bar=dict(mass=..., force=..., ...)`` for the rest."""
        from ..dump import ContactDump, read_dump

        d = dump if isinstance(dump, ContactDump) else read_dump(dump)
        P, m = d.particles, d.material
        walls = {name: pos for pid, (name, pos) in d.walls.items() if name != "bar"}
        if bar is not None:
            bar = dict(bar)
            for pid, (name, pos) in d.walls.items():
                if name == "bar":
                    bar.setdefault("y", pos)
        args = dict(kn=m["kn"], kt=m["kt"], mu=m["mu"], damp_normal=m.get("damp_normal", 0.0),
                    damp_local=m.get("damp_local", 0.0), damp_viscous=m.get("damp_viscous", 0.0),
                    density=m["density"],
                    thickness=m["thickness"], walls=walls, bar=bar, mass=P["mass"],
                    inertia=P["inertia"])
        args.update(kwargs)
        sc = cls(d.shapes, P["shape"], np.column_stack([P["x"], P["y"]]), P["theta"],
                 velocity=np.column_stack([P["vx"], P["vy"]]), omega=P["omega"], ids=P["id"],
                 shape_base=1, **args)
        sc.step_count = d.timestep
        sc.time = d.time
        return sc

    def __repr__(self):
        return (f"Scene(n={self.n}, shapes={[s.name for s in self.shapes]}, walls={self.walls}, "
                f"bar={self.bar}, rules={self.rules!r}, backend={self.backend!r}, "
                f"step={self.step_count})")
