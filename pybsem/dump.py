"""The contact dump (``docs/dump-format.md``, version 1): the dump, its reader and writer.

One file is one snapshot of every particle's contacts (written by the LAMMPS command
``write_contact_dump``, by ``pybsem.dem`` and by :func:`write_dump`).

Public API::

    read_dump(path) -> ContactDump
    read_dumps(patterns) -> list[ContactDump]      # paths and/or globs, in order
    read_dump_head(path) -> DumpHead               # up to CONTACTS; .contacts(rows)
    expand_dump_paths(patterns) -> list[str]
    parse_dump_text(text, path=None) -> ContactDump
    format_dump_text(dump) -> str
    write_dump(path, dump)                         # validated, atomic, %.17g
    ContactDump(...)                               # see the class
    DumpFormatError(ValueError)                    # .path, .line

Every error names the file and the line. The format's constants and the parser of its
text are in :mod:`pybsem.dump_format`.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field

import numpy as np

from ._files import atomic_write_text
from ._textformat import read_text
from .dump_format import (CONTACT_COLUMNS, CONTACT_INT_COLUMNS, FORMAT_VERSION, MAGIC,
                          PARTICLE_COLUMNS, PARTICLE_INT_COLUMNS, QUASISTATIC_KEYS,
                          REQUIRED_MATERIAL, ROLE_CODES, ROLES, WALL_IDS, DumpFormatError,
                          parse_contacts, parse_fields, parse_head)
from .frames import rotation, to_local
from .shapes import Shape

__all__ = [
    "ContactDump",
    "DumpFormatError",
    "LocalContacts",
    "read_dump",
    "read_dumps",
    "read_dump_head",
    "DumpHead",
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
                P[name] = _as_1d(p[name], int if name in PARTICLE_INT_COLUMNS else float, n,
                                 name)
        C = {}
        for name in CONTACT_COLUMNS:
            if name in c:
                C[name] = _as_1d(c[name], int if name in CONTACT_INT_COLUMNS else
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

    def rows_of(self, particle_ids) -> np.ndarray:
        """The PARTICLES rows of many ids at once (int64 array; KeyError names the first
        unknown id): :meth:`particle_index` of each."""
        ids = np.asarray(particle_ids, np.int64).reshape(-1)
        pid = self.particles["id"]
        rows = np.minimum(np.searchsorted(pid, ids), max(pid.shape[0] - 1, 0))
        bad = np.nonzero(pid[rows] != ids)[0] if pid.shape[0] else np.arange(ids.shape[0])
        if bad.size:
            raise KeyError(f"no particle with id {int(ids[bad[0]])}")
        return rows

    def contact_bounds(self, rows):
        """(start, stop) arrays: the CONTACTS rows ``start:stop`` of each PARTICLES row
        (:meth:`contact_slice` of each)."""
        return self._start[rows], self._stop[rows]

    def particle(self, particle_id) -> dict:
        """The particle's row as a dict of scalars."""
        i = self.particle_index(particle_id)
        return {k: v[i].item() for k, v in self.particles.items()}

    def shape_of(self, particle_id) -> Shape:
        i = self.particle_index(particle_id)
        return self.shapes[int(self.particles["shape"][i]) - 1]

    def areas(self) -> np.ndarray:
        """Each particle's area (its shape's, m^2), in PARTICLES order (that of ``ids``)."""
        per_shape = np.array([s.area for s in self.shapes], dtype=float)
        return per_shape[np.asarray(self.particles["shape"], dtype=np.int64) - 1]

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
    fmt = " ".join("%d" if c in PARTICLE_INT_COLUMNS else "%.17g"
                   for c in PARTICLE_COLUMNS)
    out.extend(fmt % row for row in zip(*cols))
    C = dump.contacts
    out.append(f"ITEM: CONTACTS {dump.n_contacts}")
    out.append(" ".join(CONTACT_COLUMNS))
    cols = [C[c].tolist() for c in CONTACT_COLUMNS]
    fmt = " ".join("%d" if c in CONTACT_INT_COLUMNS else ("%s" if c == "role" else "%.17g")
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


def parse_dump_text(text: str, path=None) -> ContactDump:
    """Parse and validate the text of a contact dump (see :func:`read_dump`)."""
    return ContactDump(**parse_fields(text, path))


def read_dump(path) -> ContactDump:
    """Read and validate one contact dump (docs/dump-format.md, version 1).

    Raises :class:`DumpFormatError` (a ValueError) whose message starts with
    ``path:line:``.
    """
    text = read_text(path, DumpFormatError)
    return parse_dump_text(text, path)


class DumpHead:
    """A dump read and checked up to its CONTACTS section, whose rows are read next
    (:meth:`contacts`), all of them or only those of a run of particles: a rank of the
    stress command parses only the contacts of the particles it computes.

    ``particles`` (the PARTICLES columns), ``shapes``, ``quasistatic``, ``material``,
    ``timestep``, ``time`` and ``path`` are those of the dump."""

    def __init__(self, path):
        self.path = path
        self._fields, self._state = parse_head(read_text(path, DumpFormatError), path)
        f = self._fields
        self.particles, self.shapes = f["particles"], f["shapes"]
        self.quasistatic = dict(flag=int(f["quasistatic"]["flag"]), **{
            k: float(v) for k, v in f["quasistatic"].items() if k != "flag"})
        self.material = f["material"]
        self.timestep, self.time = int(f["timestep"]), float(f["time"])

    def contacts(self, rows=None) -> ContactDump:
        """The :class:`ContactDump`: with every CONTACTS row, or (``rows = (lo, hi)``,
        PARTICLES rows) with the rows of those particles only, the other particles then
        having none in it (:func:`pybsem.dump_format.parse_contacts`). Call once."""
        if self._state is None:
            raise RuntimeError(f"{self.path}: the contacts were read already")
        state, self._state = self._state, None
        return ContactDump(contacts=parse_contacts(state, rows), **self._fields)


def read_dump_head(path) -> DumpHead:
    """Read and check a dump up to its CONTACTS section (:class:`DumpHead`)."""
    return DumpHead(path)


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
