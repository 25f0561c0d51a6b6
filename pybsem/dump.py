"""The contact dump (``docs/dump-format.md``, version 1): reader, writer, validation.

One file is one snapshot of every particle's contacts (written by the LAMMPS command
``write_contact_dump``, by ``pybsem.dem`` and by :func:`write_dump`).

Public API::

    read_dump(path) -> ContactDump
    read_dumps(patterns) -> list[ContactDump]      # paths and/or globs, in order
    expand_dump_paths(patterns) -> list[str]
    parse_dump_text(text, path=None) -> ContactDump
    format_dump_text(dump) -> str
    write_dump(path, dump)                         # validated, atomic, %.17g
    ContactDump(...)                               # see the class
    DumpFormatError(ValueError)                    # .path, .line

Every error names the file and the line.
"""

from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ._files import atomic_write_text
from .frames import rotation, to_local  # noqa: F401  (rotation: re-exported)
from .shapes import NAME_RE, Shape, ShapeError

__all__ = [
    "ContactDump",
    "DumpFormatError",
    "LocalContacts",
    "read_dump",
    "read_dumps",
    "expand_dump_paths",
    "parse_dump_text",
    "format_dump_text",
    "write_dump",
    "rotation",
    "FORMAT_VERSION",
    "PARTICLE_COLUMNS",
    "CONTACT_COLUMNS",
    "ROLES",
    "ROLE_CODES",
    "WALL_IDS",
    "REQUIRED_MATERIAL",
]

FORMAT_VERSION = 1
MAGIC = "BSEM CONTACT DUMP"
PARTICLE_COLUMNS = ("id", "shape", "x", "y", "theta", "vx", "vy", "omega", "fx", "fy",
                    "torque", "mass", "inertia", "ncontacts")
CONTACT_COLUMNS = ("id", "partner", "px", "py", "fx", "fy", "role", "vertex", "edge", "delta")
_P_INT = ("id", "shape", "ncontacts")
_C_INT = ("id", "partner", "vertex", "edge")
ROLES = ("active", "passive", "disk")
#: integer codes for the role column (``ContactDump.role_codes()``)
ROLE_CODES = {"active": 0, "passive": 1, "disk": 2}
#: the wall ids of contact-model.md section 4, as dump partners (negative)
WALL_IDS = {"xlo": -1, "xhi": -2, "ylo": -3, "yhi": -4, "bar": -5}
REQUIRED_MATERIAL = ("kn", "kt", "mu", "density", "thickness")
QUASISTATIC_KEYS = ("flag", "max_force", "max_torque", "max_velocity", "max_omega")
SECTIONS = ("BSEM CONTACT DUMP", "TIMESTEP", "UNITS", "MATERIAL", "QUASISTATIC", "SHAPES",
            "WALLS", "PARTICLES", "CONTACTS")
_COUNTED = {"SHAPES", "WALLS", "PARTICLES", "CONTACTS"}


class DumpFormatError(ValueError):
    """A malformed contact dump; the message starts with ``file:line:``."""

    def __init__(self, path, line, message):
        self.path = None if path is None else str(path)
        self.line = line
        self.reason = message
        where = self.path or "<contact dump>"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {message}")


@dataclass
class LocalContacts:
    """One particle's contacts in its local frame: p_local = R(-theta)(p - s),
    f_local = R(-theta) f (the force ON the particle)."""

    points: np.ndarray  # (k, 2)
    forces: np.ndarray  # (k, 2)
    role: np.ndarray  # (k,) str
    vertex: np.ndarray  # (k,) int
    edge: np.ndarray  # (k,) int
    partner: np.ndarray  # (k,) int
    delta: np.ndarray  # (k,)
    shape: Shape

    def __len__(self):
        return int(self.points.shape[0])


def _as_1d(v, dtype, n, name):
    a = np.asarray(v)
    if a.ndim == 0:
        a = np.full(n, a)
    a = a.reshape(-1)
    if dtype is int:
        if a.size and a.dtype.kind == "f":
            if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
                raise ValueError(f"column {name!r} must hold integers")
        a = a.astype(np.int64)
    elif dtype is str:
        a = a.astype(str)
    else:
        a = a.astype(np.float64)
    if a.shape[0] != n:
        raise ValueError(f"column {name!r} has {a.shape[0]} entries, expected {n}")
    return a


@dataclass(eq=False, kw_only=True)
class ContactDump:
    """One snapshot of a packing and its contacts.

    ``particles`` and ``contacts`` are dicts of 1-D numpy arrays keyed by the column names
    of ``PARTICLE_COLUMNS`` / ``CONTACT_COLUMNS`` (``role`` is a str array). On
    construction, the rows are sorted (particles by id, contacts by (id, partner, vertex,
    edge)) and missing columns are filled in: ``vx vy omega`` 0, ``fx fy torque`` the sums
    of the particle's contact forces/torques, ``mass inertia`` from the shape and the
    material's density and thickness, ``ncontacts`` counted, contact ``vertex``/``edge``
    -1 (``vertex`` 0 for role ``disk``), ``delta`` 0. ``shapes[i - 1]`` is shape index i.
    """

    shapes: list
    particles: dict
    contacts: dict
    version: int = FORMAT_VERSION
    timestep: int = 0
    time: float = 0.0
    units: str = "si"
    material: dict = field(default_factory=dict)
    quasistatic: dict = field(default_factory=dict)
    walls: dict = field(default_factory=dict)
    path: str | None = None

    def __post_init__(self):
        self.shapes = list(self.shapes)
        self.material = {str(k): float(v) for k, v in dict(self.material).items()}
        qs = dict(flag=0, max_force=0.0, max_torque=0.0, max_velocity=0.0, max_omega=0.0)
        qs.update(self.quasistatic or {})
        self.quasistatic = {k: (int(qs[k]) if k == "flag" else float(qs[k]))
                            for k in QUASISTATIC_KEYS}
        self.walls = {int(k): (str(v[0]), float(v[1])) for k, v in dict(self.walls).items()}
        self.timestep = int(self.timestep)
        self.time = float(self.time)
        self.version = int(self.version)
        self._normalise()

    # ---------------------------------------------------------------- construction
    def _normalise(self):
        p = dict(self.particles)
        c = dict(self.contacts)
        unknown = (set(p) - set(PARTICLE_COLUMNS)) | (set(c) - set(CONTACT_COLUMNS))
        if unknown:
            raise ValueError(f"unknown columns: {sorted(unknown)}")
        for need in ("id", "shape", "x", "y"):
            if need not in p:
                raise ValueError(f"particles need the column {need!r}")
        n = np.asarray(p["id"]).reshape(-1).shape[0]
        c_id = np.asarray(c.get("id", np.zeros(0, np.int64))).reshape(-1)
        k = c_id.shape[0]
        for need in ("id", "partner", "px", "py", "fx", "fy", "role"):
            if need not in c and k:
                raise ValueError(f"contacts need the column {need!r}")
        P = {}
        for name in PARTICLE_COLUMNS:
            if name in p:
                P[name] = _as_1d(p[name], int if name in _P_INT else float, n, name)
        C = {}
        for name in CONTACT_COLUMNS:
            if name in c:
                C[name] = _as_1d(c[name], int if name in _C_INT else
                                 (str if name == "role" else float), k, name)
            elif name in ("id", "partner", "vertex", "edge"):
                C[name] = np.full(k, -1, np.int64)
            elif name == "role":
                C[name] = np.full(k, "active", dtype="<U7")
            else:
                C[name] = np.zeros(k)
        if "vertex" not in c:
            C["vertex"] = np.where(C["role"] == "disk", 0, C["vertex"])
        C["role"] = C["role"].astype("<U7")
        # sort
        order = np.argsort(P["id"], kind="stable")
        P = {key: val[order] for key, val in P.items()}
        corder = np.lexsort((C["edge"], C["vertex"], C["partner"], C["id"]))
        C = {key: val[corder] for key, val in C.items()}
        # fill in derived columns
        for name in ("theta", "vx", "vy", "omega"):
            P.setdefault(name, np.zeros(n))
        if n:
            idx = np.searchsorted(P["id"], C["id"])
            ok = (idx < n) & (P["id"][np.minimum(idx, n - 1)] == C["id"])
        else:
            idx = np.zeros(k, np.int64)
            ok = np.zeros(k, bool)
        if "ncontacts" not in P:
            P["ncontacts"] = np.bincount(idx[ok], minlength=n).astype(np.int64)[:n]
        if "fx" not in P or "fy" not in P or "torque" not in P:
            fx = np.zeros(n)
            fy = np.zeros(n)
            tq = np.zeros(n)
            if k:
                ii = idx[ok]
                rx = C["px"][ok] - P["x"][ii]
                ry = C["py"][ok] - P["y"][ii]
                np.add.at(fx, ii, C["fx"][ok])
                np.add.at(fy, ii, C["fy"][ok])
                np.add.at(tq, ii, rx * C["fy"][ok] - ry * C["fx"][ok])
            P.setdefault("fx", fx)
            P.setdefault("fy", fy)
            P.setdefault("torque", tq)
        if "mass" not in P or "inertia" not in P:
            rho = self.material.get("density")
            th = self.material.get("thickness", 1.0)
            if rho is None:
                raise ValueError("mass/inertia missing and no material density to compute them")
            area = np.array([self._shape_attr(s, "area") for s in P["shape"]])
            imass = np.array([self._shape_attr(s, "inertia") for s in P["shape"]])
            P.setdefault("mass", rho * th * area)
            P.setdefault("inertia", rho * th * area * imass)
        self.particles = {name: P[name] for name in PARTICLE_COLUMNS}
        self.contacts = {name: C[name] for name in CONTACT_COLUMNS}
        self._index = {int(pid): i for i, pid in enumerate(self.particles["id"])}
        # contact offsets per particle (contacts sorted by id)
        cid = self.contacts["id"]
        pid = self.particles["id"]
        self._start = np.searchsorted(cid, pid, side="left")
        self._stop = np.searchsorted(cid, pid, side="right")

    def _shape_attr(self, index, attr):
        i = int(index)
        if not 1 <= i <= len(self.shapes):
            raise ValueError(f"shape index {i} does not exist (1..{len(self.shapes)})")
        return getattr(self.shapes[i - 1], attr)

    # ---------------------------------------------------------------- accessors
    @property
    def n_particles(self) -> int:
        return int(self.particles["id"].shape[0])

    @property
    def n_contacts(self) -> int:
        return int(self.contacts["id"].shape[0])

    @property
    def ids(self) -> np.ndarray:
        return self.particles["id"]

    def particle_index(self, particle_id) -> int:
        try:
            return self._index[int(particle_id)]
        except KeyError:
            raise KeyError(f"no particle with id {particle_id}") from None

    def particle(self, particle_id) -> dict:
        """The particle's row as a dict of scalars."""
        i = self.particle_index(particle_id)
        return {k: v[i].item() for k, v in self.particles.items()}

    def shape_of(self, particle_id) -> Shape:
        i = self.particle_index(particle_id)
        return self.shapes[int(self.particles["shape"][i]) - 1]

    def contact_slice(self, particle_id) -> slice:
        i = self.particle_index(particle_id)
        return slice(int(self._start[i]), int(self._stop[i]))

    def contacts_of(self, particle_id) -> dict:
        """The particle's CONTACTS rows: a dict of array views (global frame)."""
        sl = self.contact_slice(particle_id)
        return {k: v[sl] for k, v in self.contacts.items()}

    def local_frame(self, particle_id) -> LocalContacts:
        """The particle's contact points and forces in its local frame."""
        i = self.particle_index(particle_id)
        sl = slice(int(self._start[i]), int(self._stop[i]))
        c = self.contacts
        pts, frc = to_local(np.column_stack([c["px"][sl], c["py"][sl]]),
                            np.column_stack([c["fx"][sl], c["fy"][sl]]),
                            (self.particles["x"][i], self.particles["y"][i]),
                            float(self.particles["theta"][i]))
        return LocalContacts(pts, frc, c["role"][sl], c["vertex"][sl], c["edge"][sl],
                             c["partner"][sl], c["delta"][sl],
                             self.shapes[int(self.particles["shape"][i]) - 1])

    def role_codes(self) -> np.ndarray:
        """The role column as int codes (``ROLE_CODES``)."""
        out = np.full(self.n_contacts, -1, np.int8)
        for name, code in ROLE_CODES.items():
            out[self.contacts["role"] == name] = code
        return out

    def positions(self) -> np.ndarray:
        return np.column_stack([self.particles["x"], self.particles["y"]])

    def validate(self) -> None:
        """Run every check of the reader on this dump (raises DumpFormatError)."""
        parse_dump_text(format_dump_text(self), self.path or "<contact dump>")

    def __repr__(self):
        return (f"ContactDump(path={self.path!r}, timestep={self.timestep}, "
                f"particles={self.n_particles}, contacts={self.n_contacts}, "
                f"shapes={[s.name for s in self.shapes]})")


# ------------------------------------------------------------------------------ writing


def _g(x) -> str:
    return "%.17g" % x


def format_dump_text(dump: ContactDump) -> str:
    """The text of ``dump`` in the version-1 format (floats at full precision, %.17g)."""
    out = [f"ITEM: {MAGIC}", str(int(dump.version)), "ITEM: TIMESTEP",
           f"{int(dump.timestep)} {_g(dump.time)}", "ITEM: UNITS", str(dump.units),
           "ITEM: MATERIAL",
           " ".join(f"{k} {_g(v)}" for k, v in dump.material.items()),
           "ITEM: QUASISTATIC"]
    q = dump.quasistatic
    out.append(" ".join([str(int(q["flag"]))] + [_g(q[k]) for k in QUASISTATIC_KEYS[1:]]))
    out.append(f"ITEM: SHAPES {len(dump.shapes)}")
    for i, s in enumerate(dump.shapes, start=1):
        xy = " ".join(_g(x) for x in s.vertices.reshape(-1))
        out.append(f"{i} {s.name} {_g(s.sphero_radius)} {s.n_vertices} {xy}")
    out.append(f"ITEM: WALLS {len(dump.walls)}")
    for partner in sorted(dump.walls, reverse=True):
        name, pos = dump.walls[partner]
        out.append(f"{int(partner)} {name} {_g(pos)}")
    P = dump.particles
    n = dump.n_particles
    out.append(f"ITEM: PARTICLES {n}")
    out.append(" ".join(PARTICLE_COLUMNS))
    cols = [P[c].tolist() for c in PARTICLE_COLUMNS]
    fmt = " ".join("%d" if c in _P_INT else "%.17g" for c in PARTICLE_COLUMNS)
    out.extend(fmt % row for row in zip(*cols))
    C = dump.contacts
    out.append(f"ITEM: CONTACTS {dump.n_contacts}")
    out.append(" ".join(CONTACT_COLUMNS))
    cols = [C[c].tolist() for c in CONTACT_COLUMNS]
    fmt = " ".join("%d" if c in _C_INT else ("%s" if c == "role" else "%.17g")
                   for c in CONTACT_COLUMNS)
    out.extend(fmt % row for row in zip(*cols))
    return "\n".join(out) + "\n"


def write_dump(path, dump: ContactDump) -> None:
    """Write ``dump`` to ``path``: validated first (every reader check), then atomically
    (a temporary file in the same directory, then os.replace), so that a failure leaves
    nothing half-written."""
    text = format_dump_text(dump)
    try:
        parse_dump_text(text, path)
    except DumpFormatError as exc:
        raise DumpFormatError(path, exc.line, f"refusing to write an invalid dump: "
                              f"{exc.reason}") from None
    atomic_write_text(path, text)


# ------------------------------------------------------------------------------ reading


class _Reader:
    def __init__(self, text: str, path):
        self.path = path
        self.lines = text.split("\n")
        if self.lines and self.lines[-1] == "":
            self.lines.pop()
        self.i = 0  # index of the next line

    def err(self, line, msg):
        return DumpFormatError(self.path, line, msg)

    def next_nonblank(self):
        """(line number, stripped text) of the next non-blank line, or (None, None)."""
        while self.i < len(self.lines):
            s = self.lines[self.i].strip()
            self.i += 1
            if s:
                return self.i, s
        return None, None

    def last_line(self):
        return max(len(self.lines), 1)

    def section(self, expected: str):
        """Read 'ITEM: expected [n]'; returns (line, count or None)."""
        no, s = self.next_nonblank()
        if no is None:
            raise self.err(self.last_line(), f"file ends before 'ITEM: {expected}' "
                           "(truncated?)")
        if not s.startswith("ITEM:"):
            raise self.err(no, f"expected 'ITEM: {expected}', got {s[:60]!r}")
        body = s[5:].strip()
        name, rest = None, []
        for sec in SECTIONS:
            if body == sec or body.startswith(sec + " "):
                name, rest = sec, body[len(sec):].split()
                break
        if name is None:
            raise self.err(no, f"unknown section 'ITEM: {body}' (expected 'ITEM: {expected}')")
        if name != expected:
            raise self.err(no, f"wrong section order: expected 'ITEM: {expected}', got "
                           f"'ITEM: {body}' (order: {', '.join(SECTIONS)})")
        count = None
        if expected in _COUNTED:
            if len(rest) != 1:
                raise self.err(no, f"ITEM: {name}: expected one row count after the name, "
                               f"got {' '.join(rest)!r}")
            try:
                count = int(rest[0])
            except ValueError:
                raise self.err(no, f"ITEM: {name}: bad row count {rest[0]!r}") from None
            if count < 0:
                raise self.err(no, f"ITEM: {name}: negative row count {count}")
        elif rest:
            raise self.err(no, f"ITEM: {name}: unexpected {' '.join(rest)!r} after the name")
        return no, count

    def value_line(self, what):
        no, s = self.next_nonblank()
        if no is None:
            raise self.err(self.last_line(), f"file ends before the {what} line (truncated?)")
        if s.startswith("ITEM:"):
            raise self.err(no, f"expected the {what} line, got {s[:60]!r}")
        return no, s.split()

    def rows(self, section, n):
        """n data lines of a section: (line numbers array, list of token lists)."""
        nos, toks = [], []
        while len(toks) < n:
            no, s = self.next_nonblank()
            if no is None:
                raise self.err(self.last_line(), f"ITEM: {section} {n}: file ends after "
                               f"{len(toks)} of {n} rows (truncated?)")
            if s.startswith("ITEM:"):
                raise self.err(no, f"ITEM: {section} {n}: only {len(toks)} rows before "
                               f"{s[:40]!r} (wrong count?)")
            nos.append(no)
            toks.append(s.split())
        return np.array(nos, dtype=np.int64), toks


def _num(r: _Reader, line, tok, what) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise r.err(line, f"{what}: not a number: {tok!r}") from None
    if not math.isfinite(v):
        raise r.err(line, f"{what}: not a finite number: {tok!r}")
    return v


def _int(r: _Reader, line, tok, what) -> int:
    try:
        return int(tok)
    except ValueError:
        raise r.err(line, f"{what}: not an integer: {tok!r}") from None


def _table(r: _Reader, section, nos, toks, columns, int_cols, str_cols=()):
    """Convert token rows to a dict of column arrays, with line-accurate errors."""
    ncol = len(columns)
    for no, t in zip(nos, toks):
        if len(t) != ncol:
            raise r.err(int(no), f"ITEM: {section}: expected {ncol} fields "
                        f"({' '.join(columns)}), got {len(t)}")
    n = len(toks)
    arr = np.array(toks, dtype=str).reshape(n, ncol)
    out = {}
    for j, name in enumerate(columns):
        col = arr[:, j]
        if name in str_cols:
            out[name] = col.astype("<U7") if n else np.zeros(0, "<U7")
            continue
        kind = np.int64 if name in int_cols else np.float64
        try:
            vals = col.astype(kind) if n else np.zeros(0, kind)
        except (ValueError, OverflowError):
            vals = None
        if vals is None:
            conv = int if kind is np.int64 else float
            for i, tok in enumerate(col):
                try:
                    conv(tok)
                except ValueError:
                    what = "an integer" if kind is np.int64 else "a number"
                    raise r.err(int(nos[i]), f"ITEM: {section}: column {name!r}: not {what}: "
                                f"{str(tok)!r}") from None
            raise r.err(int(nos[0]), f"ITEM: {section}: column {name!r}: bad values")
        if kind is np.float64:
            bad = np.nonzero(~np.isfinite(vals))[0]
            if bad.size:
                i = int(bad[0])
                raise r.err(int(nos[i]), f"ITEM: {section}: column {name!r}: not a finite "
                            f"number: {str(col[i])!r}")
        out[name] = vals
    return out


def parse_dump_text(text: str, path=None) -> ContactDump:
    """Parse and validate the text of a contact dump (see :func:`read_dump`)."""
    r = _Reader(text, path)

    # header sections
    r.section(MAGIC)
    no, t = r.value_line("format version")
    if len(t) != 1:
        raise r.err(no, f"expected the format version (one integer), got {' '.join(t)!r}")
    version = _int(r, no, t[0], "format version")
    if version != FORMAT_VERSION:
        raise r.err(no, f"unsupported dump format version {version} (this reader knows "
                    f"version {FORMAT_VERSION})")

    r.section("TIMESTEP")
    no, t = r.value_line("TIMESTEP")
    if len(t) != 2:
        raise r.err(no, f"TIMESTEP: expected 'step time', got {' '.join(t)!r}")
    timestep = _int(r, no, t[0], "TIMESTEP step")
    time = _num(r, no, t[1], "TIMESTEP time")

    r.section("UNITS")
    no, t = r.value_line("UNITS")
    if t != ["si"]:
        raise r.err(no, f"UNITS: only 'si' is supported, got {' '.join(t)!r}")

    r.section("MATERIAL")
    no, t = r.value_line("MATERIAL")
    if len(t) % 2:
        raise r.err(no, "MATERIAL: expected 'key value' pairs, got an odd number of fields")
    material = {}
    for k in range(0, len(t), 2):
        key = t[k]
        if key in material:
            raise r.err(no, f"MATERIAL: duplicate key {key!r}")
        try:
            float(key)
            is_number = True
        except ValueError:
            is_number = False
        if is_number:
            raise r.err(no, f"MATERIAL: expected a key, got the number {key!r}")
        material[key] = _num(r, no, t[k + 1], f"MATERIAL {key}")
    missing = [k for k in REQUIRED_MATERIAL if k not in material]
    if missing:
        raise r.err(no, f"MATERIAL: missing {', '.join(missing)} (required: "
                    f"{' '.join(REQUIRED_MATERIAL)})")

    r.section("QUASISTATIC")
    no, t = r.value_line("QUASISTATIC")
    if len(t) != 5:
        raise r.err(no, "QUASISTATIC: expected 'flag max_F max_tau max_v max_omega', got "
                    f"{len(t)} fields")
    flag = _int(r, no, t[0], "QUASISTATIC flag")
    if flag not in (0, 1):
        raise r.err(no, f"QUASISTATIC: flag must be 0 or 1, got {t[0]!r}")
    quasi = {"flag": flag}
    for key, tok in zip(QUASISTATIC_KEYS[1:], t[1:]):
        quasi[key] = _num(r, no, tok, f"QUASISTATIC {key}")

    # shapes
    _, nshape = r.section("SHAPES")
    nos, toks = r.rows("SHAPES", nshape)
    shapes = []
    names = {}
    for i, (no, t) in enumerate(zip(nos.tolist(), toks), start=1):
        if len(t) < 6:
            raise r.err(no, f"SHAPES: expected 'index name sphero_radius nvertex x0 y0 ...', "
                        f"got {len(t)} fields")
        idx = _int(r, no, t[0], "SHAPES index")
        if idx != i:
            raise r.err(no, f"SHAPES: index {idx} out of order (expected {i})")
        name = t[1]
        if not NAME_RE.match(name):
            raise r.err(no, f"SHAPES: invalid shape name {name!r}")
        if name in names:
            raise r.err(no, f"SHAPES: duplicate shape name {name!r} (line {names[name]})")
        names[name] = no
        a = _num(r, no, t[2], "SHAPES sphero_radius")
        if not a > 0:
            raise r.err(no, f"SHAPES: sphero_radius must be > 0, got {t[2]!r}")
        nv = _int(r, no, t[3], "SHAPES nvertex")
        if nv < 1:
            raise r.err(no, f"SHAPES: nvertex must be >= 1, got {t[3]!r}")
        if len(t) != 4 + 2 * nv:
            raise r.err(no, f"SHAPES: nvertex {nv} needs {2 * nv} coordinates, got "
                        f"{len(t) - 4}")
        xy = [_num(r, no, tok, "SHAPES vertex coordinate") for tok in t[4:]]
        try:
            shp = Shape(name, np.array(xy).reshape(nv, 2), a)
        except ShapeError as exc:
            raise r.err(no, f"SHAPES: shape {name!r}: {exc}") from None
        if float(np.hypot(*shp.centroid)) > 1e-9 * shp.bounding_radius:
            raise r.err(no, f"SHAPES: shape {name!r} is not centred: its centroid is at "
                        f"({shp.centroid[0]:.6g}, {shp.centroid[1]:.6g})")
        shapes.append(shp)

    # walls
    _, nwall = r.section("WALLS")
    nos, toks = r.rows("WALLS", nwall)
    walls = {}
    for no, t in zip(nos.tolist(), toks):
        if len(t) != 3:
            raise r.err(no, f"WALLS: expected 'partner name position', got {len(t)} fields")
        partner = _int(r, no, t[0], "WALLS partner")
        if partner >= 0:
            raise r.err(no, f"WALLS: partner must be a negative wall id, got {t[0]!r}")
        name = t[1]
        if name in WALL_IDS and WALL_IDS[name] != partner:
            raise r.err(no, f"WALLS: wall {name!r} has partner {WALL_IDS[name]}, got {partner}")
        if partner in walls:
            raise r.err(no, f"WALLS: duplicate partner {partner}")
        walls[partner] = (name, _num(r, no, t[2], "WALLS position"))

    # particles
    _, npart = r.section("PARTICLES")
    no, t = r.value_line("PARTICLES column header")
    if t != list(PARTICLE_COLUMNS):
        raise r.err(no, f"PARTICLES: column header must be '{' '.join(PARTICLE_COLUMNS)}', "
                    f"got {' '.join(t)!r}")
    pnos, toks = r.rows("PARTICLES", npart)
    P = _table(r, "PARTICLES", pnos, toks, PARTICLE_COLUMNS, _P_INT)
    pid = P["id"]
    if npart:
        bad = np.nonzero(pid <= 0)[0]
        if bad.size:
            raise r.err(int(pnos[bad[0]]), f"PARTICLES: id must be > 0, got {pid[bad[0]]}")
        bad = np.nonzero(np.diff(pid) <= 0)[0]
        if bad.size:
            i = int(bad[0]) + 1
            raise r.err(int(pnos[i]), f"PARTICLES: ids must be unique and sorted, id "
                        f"{pid[i]} after {pid[i - 1]}")
        sh = P["shape"]
        bad = np.nonzero((sh < 1) | (sh > len(shapes)))[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(pnos[i]), f"PARTICLES: unknown shape index {sh[i]} (SHAPES has "
                        f"1..{len(shapes)})")
        for col in ("mass", "inertia"):
            bad = np.nonzero(~(P[col] > 0))[0]
            if bad.size:
                i = int(bad[0])
                raise r.err(int(pnos[i]), f"PARTICLES: {col} must be > 0, got {P[col][i]!r}")
        bad = np.nonzero(P["ncontacts"] < 0)[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(pnos[i]), f"PARTICLES: negative ncontacts {P['ncontacts'][i]}")

    # contacts
    _, ncont = r.section("CONTACTS")
    no, t = r.value_line("CONTACTS column header")
    if t != list(CONTACT_COLUMNS):
        raise r.err(no, f"CONTACTS: column header must be '{' '.join(CONTACT_COLUMNS)}', "
                    f"got {' '.join(t)!r}")
    cnos, toks = r.rows("CONTACTS", ncont)
    C = _table(r, "CONTACTS", cnos, toks, CONTACT_COLUMNS, _C_INT, ("role",))
    extra_no, extra = r.next_nonblank()
    if extra_no is not None:
        raise r.err(extra_no, f"unexpected content after the CONTACTS section: {extra[:60]!r} "
                    "(one snapshot per file; wrong CONTACTS count?)")

    if ncont:
        cid, partner = C["id"], C["partner"]
        # the particle of each row
        idx = np.searchsorted(pid, cid)
        idx_c = np.minimum(idx, max(npart - 1, 0))
        known = (idx < npart) & (pid[idx_c] == cid) if npart else np.zeros(ncont, bool)
        bad = np.nonzero(~known)[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(cnos[i]), f"CONTACTS: id {cid[i]} is not a particle")
        # sorted by (id, partner, vertex, edge)
        keys = np.column_stack([cid, partner, C["vertex"], C["edge"]])
        d = np.diff(keys, axis=0)
        # first nonzero difference of each consecutive pair must be >= 0
        nz = d != 0
        first = np.argmax(nz, axis=1)
        lead = d[np.arange(d.shape[0]), first] if d.shape[0] else np.zeros(0)
        bad = np.nonzero(lead < 0)[0]
        if bad.size:
            i = int(bad[0]) + 1
            raise r.err(int(cnos[i]), "CONTACTS: rows must be sorted by (id, partner, vertex, "
                        f"edge): ({' '.join(map(str, keys[i]))}) after "
                        f"({' '.join(map(str, keys[i - 1]))})")
        # partners
        for i in np.nonzero(partner == 0)[0][:1]:
            raise r.err(int(cnos[i]), "CONTACTS: partner 0 is neither a particle nor a wall")
        pos = partner > 0
        pidx = np.searchsorted(pid, partner)
        pidx_c = np.minimum(pidx, max(npart - 1, 0))
        bad = np.nonzero(pos & ~((pidx < npart) & (pid[pidx_c] == partner)))[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(cnos[i]), f"CONTACTS: partner {partner[i]} is not a particle")
        bad = np.nonzero(pos & (partner == cid))[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(cnos[i]), f"CONTACTS: particle {cid[i]} in contact with itself")
        wall_ids = np.array(sorted(walls), dtype=np.int64)
        bad = np.nonzero(~pos & ~np.isin(partner, wall_ids))[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(cnos[i]), f"CONTACTS: partner {partner[i]} is not a wall listed in "
                        f"WALLS ({' '.join(map(str, wall_ids)) or 'none'})")
        # roles against the shapes
        role, vert, edge = C["role"], C["vertex"], C["edge"]
        bad = np.nonzero(~np.isin(role, ROLES))[0]
        if bad.size:
            i = int(bad[0])
            raise r.err(int(cnos[i]), f"CONTACTS: unknown role {str(role[i])!r} (active, passive, "
                        "disk)")
        nverts = np.array([s.n_vertices for s in shapes])[P["shape"][idx] - 1]
        isdisk = nverts == 1
        checks = [
            (isdisk & (role != "disk"), "a disk particle's row must have role 'disk'"),
            (~isdisk & (role == "disk"), "role 'disk' on a particle that is not a disk"),
            ((role == "disk") & ((vert != 0) | (edge != -1)), "role 'disk' needs vertex 0 and "
             "edge -1"),
            ((role == "active") & ((vert < 0) | (vert >= nverts) | (edge != -1)),
             "role 'active' needs a vertex index of the particle's shape and edge -1"),
            ((role == "passive") & ((vert != -1) | (edge < 0) | (edge >= nverts)),
             "role 'passive' needs vertex -1 and an edge index of the particle's shape"),
            (~pos & (role == "passive"), "a wall contact must be 'active' or 'disk' on the "
             "particle's row"),
        ]
        for mask, msg in checks:
            bad = np.nonzero(mask)[0]
            if bad.size:
                i = int(bad[0])
                raise r.err(int(cnos[i]), f"CONTACTS: {msg} (role {role[i]}, vertex {vert[i]}, "
                            f"edge {edge[i]}, shape with {nverts[i]} vertices)")
        counts = np.bincount(idx, minlength=npart)
    else:
        counts = np.zeros(npart, np.int64)
    bad = np.nonzero(counts != P["ncontacts"])[0]
    if bad.size:
        i = int(bad[0])
        raise r.err(int(pnos[i]), f"PARTICLES: particle {pid[i]} has ncontacts "
                    f"{P['ncontacts'][i]} but {counts[i]} CONTACTS rows")

    return ContactDump(version=version, timestep=timestep, time=time, units="si",
                       material=material, quasistatic=quasi, shapes=shapes, walls=walls,
                       particles=P, contacts=C, path=None if path is None else str(path))


def read_dump(path) -> ContactDump:
    """Read and validate one contact dump (docs/dump-format.md, version 1).

    Raises :class:`DumpFormatError` (a ValueError) whose message starts with
    ``path:line:``.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise DumpFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise DumpFormatError(path, None, f"not a text file ({exc.reason})") from None
    return parse_dump_text(text, path)


def expand_dump_paths(patterns) -> list:
    """Paths for ``patterns`` in order: an existing file is taken as is, anything else is
    a glob (sorted); a pattern that matches nothing is an error."""
    if isinstance(patterns, (str, os.PathLike)):
        patterns = [patterns]
    out = []
    for pat in patterns:
        pat = os.fspath(pat)
        if os.path.isfile(pat):
            out.append(pat)
            continue
        hits = sorted(p for p in glob.glob(pat) if os.path.isfile(p))
        if not hits:
            raise DumpFormatError(pat, None, "no such file" if not glob.has_magic(pat)
                                  else "the pattern matches no file")
        out.extend(hits)
    return out


def read_dumps(patterns) -> list:
    """Read every dump named by ``patterns`` (paths and/or globs), in order."""
    return [read_dump(p) for p in expand_dump_paths(patterns)]
