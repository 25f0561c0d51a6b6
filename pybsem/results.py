"""Read a ``python -m pybsem.stress`` results file: format 2 (the stacked, compact
layout) or format 1 (either of its layouts, per-particle or stacked).

``read_results(path)`` returns ``{(dump index, particle id): {name: value}}`` with the same
names whatever wrote the file: ``points``, ``trusted``, ``points_global``, ``sigma``,
``sigma_global``, ``principal``, ``angle``, ``max_principal`` and the particle attributes
(``position``, ``theta``, ``ncontacts``, ``imbalance_force``, ..., ``shape``,
``shape_index``, ``shape_group``). Of format 2 only the global tensor is stored (float32
unless the file says otherwise), the rest is derived here in float64: the local tensor
``R^T sigma R``, the principal stresses and their direction, and the global points
``s + R(theta) x`` from each particle's pose. :func:`iter_groups` reads a large file one
shape group (and batch of rows) at a time. See ``docs/hdf5-format.md``.
"""

from __future__ import annotations

import numpy as np

from .frames import principal_stresses, rotate_stress, to_global

__all__ = ["read_results", "iter_groups", "StackedGroup", "layout_of", "locate",
           "format_version", "rotate_rows", "global_points", "principal_rows", "derived"]

#: stacked dataset -> per-particle attribute of the same value
_STACKED_ATTRS = {"positions": "position", "theta": "theta", "ncontacts": "ncontacts",
                  "imbalance_force": "imbalance_force",
                  "imbalance_force_local": "imbalance_force_local",
                  "imbalance_moment": "imbalance_moment",
                  "imbalance_relative": "imbalance_relative",
                  "contact_force_sum": "contact_force_sum",
                  "contact_moment_sum": "contact_moment_sum",
                  "shape_index": "shape_index", "dump_force": "dump_force",
                  "dump_torque": "dump_torque"}
_FIELDS = ("points_global", "sigma", "sigma_global", "principal", "angle", "max_principal")


def rotate_rows(sigma, theta, out=None):
    """R sigma R^T of each particle: (k, m, 3) tensors, (k,) orientations (rad); into
    ``out`` (any float type) if given. ``pybsem.frames.rotate_stress`` with one theta per
    particle (bitwise ``rotate_stress(sigma[j], theta[j])``)."""
    return rotate_stress(sigma, np.asarray(theta, float).reshape(-1, 1), out=out)


def global_points(points, positions, theta, out=None):
    """(k, m, 2) global points ``s_j + R(theta_j) x`` of local points: (m, 2) shared by
    every particle, or (k, m, 2); into ``out`` if given. ``pybsem.frames.to_global`` with
    one pose per particle (bitwise ``to_global(points, positions[j], theta[j])``)."""
    p = np.asarray(points, float)
    if p.ndim == 2:
        p = p[None, :, :]
    pos = np.asarray(positions, float).reshape(-1, 1, 2)
    return to_global(p, pos, np.asarray(theta, float).reshape(-1, 1), out=out)


def principal_rows(sigma):
    """``principal_stresses`` of (..., 3) tensors: (..., 3) [sigma_1, sigma_2, angle]."""
    sg = np.asarray(sigma, float)
    return principal_stresses(sg.reshape(-1, 3)).reshape(sg.shape)


def derived(sigma, theta, s, points, quantities):
    """Everything that format 1 stores for one particle."""
    sg = rotate_stress(sigma, theta)
    res = {"points_global": to_global(points, s, theta), "_sigma_global": sg}
    if "sigma" in quantities:
        res["sigma"] = sigma
        res["sigma_global"] = sg
    if "principal" in quantities or "max_principal" in quantities:
        p = principal_stresses(sg)
        if "principal" in quantities:
            res["principal"] = np.ascontiguousarray(p[:, :2])
            res["angle"] = np.ascontiguousarray(p[:, 2])
        if "max_principal" in quantities:
            res["max_principal"] = np.ascontiguousarray(p[:, 0])
    return res


def _str(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def layout_of(f) -> str:
    """``"stacked"`` or ``"per-particle"`` for an open h5py File (format 2 is stacked)."""
    return _str(f.attrs.get("layout", "per-particle"))


def format_version(f) -> int:
    """The ``format_version`` of an open results file (1 or 2)."""
    return int(f.attrs["format_version"])


def locate(f, dump, pid):
    """Stacked layouts (format 1 stacked, format 2): the group (h5py Group) and row of particle ``pid`` of dump ``dump``
    (a binary search in ``/dumps/<k>/ids``); KeyError if it is not stored."""
    dg = f[f"dumps/{dump}"]
    ids = dg["ids"][()]
    j = int(np.searchsorted(ids, pid))
    if j >= ids.size or ids[j] != pid:
        raise KeyError(f"particle {pid} is not in /dumps/{dump}")
    groups = dg.attrs["groups"]
    return dg["stacked"][_str(groups[int(dg["group"][j])])], int(dg["row"][j])


def _scalar(v):
    v = np.asarray(v)
    return v.item() if v.ndim == 0 else v


class StackedGroup:
    """One shape group of one dump of a format-2 file (an open h5py group): the ids, the
    local points and the per-particle values, and :meth:`field` to read a per-point field
    of some rows, derived where it is not stored."""

    def __init__(self, k, g):
        self.k = k
        self.group = g
        self.name = g.name.rsplit("/", 1)[-1]
        self.shape = _str(g.attrs["shape"])
        self.shape_group = _str(g.attrs["shape_group"])
        self.m = int(g.attrs["points_per_particle"])
        self.ids = g["ids"][()]
        self.points = g["points"][()]
        self.trusted = g["trusted"][()]
        self.stored = [n for n in _FIELDS if n in g]

    def __len__(self):
        return int(self.ids.size)

    def values(self, name, rows=slice(None)):
        """A per-particle dataset (``positions``, ``theta``, ...) for ``rows``."""
        return self.group[name][rows]

    def _points_field(self, name, rows):
        g, m = self.group, self.m
        r = range(len(self))[rows]
        a, b = (r.start, r.stop) if r.step == 1 else (None, None)
        if a is None:
            raise ValueError("rows must be a contiguous slice")
        v = g[name][a * m:b * m]
        return v.reshape((b - a, m) + v.shape[1:])

    def field(self, name, rows=slice(None)):
        """``(rows, m, ...)`` float64 values of a per-point field: stored, or derived from
        the stored global tensor and the pose (``points_global``: always from the pose,
        float64; the stored float32 copy is for viewers)."""
        if name == "points_global":
            return global_points(self.points, self.values("positions", rows),
                                 self.values("theta", rows))
        if name in self.stored:
            return self._points_field(name, rows).astype(np.float64)
        if name not in _FIELDS:
            raise KeyError(name)
        sg = self.field("sigma_global", rows)
        if name == "sigma":  # R^T sigma R = R(-theta) sigma R(-theta)^T
            return rotate_rows(sg, -np.asarray(self.values("theta", rows), float))
        p = principal_rows(sg)
        if name == "max_principal":
            return p[..., 0]
        return p[..., :2] if name == "principal" else p[..., 2]


def iter_groups(f, dump=None):
    """The :class:`StackedGroup` of every dump (or of dump index ``dump``) and shape of an
    open format-2 file, in dump order."""
    keys = sorted(f["dumps"], key=int) if dump is None else [str(dump)]
    for ks in keys:
        dg = f[f"dumps/{ks}"]
        for gname in _str_list(dg.attrs["groups"]):
            yield StackedGroup(int(ks), dg["stacked"][gname])


def _str_list(v):
    return [_str(x) for x in np.atleast_1d(v)]


def _read_format2(f, dump, out):
    for sg in iter_groups(f, dump):
        data = {name: sg.field(name) for name in _FIELDS}
        small = {name: sg.values(name) for name in _STACKED_ATTRS}
        for j, pid in enumerate(sg.ids.tolist()):
            rec = {"points": sg.points, "trusted": sg.trusted}
            for name in _FIELDS:
                rec[name] = data[name][j]
            for name, attr in _STACKED_ATTRS.items():
                rec[attr] = _scalar(small[name][j])
            rec["shape"] = sg.shape
            rec["shape_group"] = sg.shape_group
            out.setdefault(sg.k, {})[int(pid)] = rec


def read_results(path, dump=None):
    """Every stored particle of the file (or of dump index ``dump`` only):
    ``{(k, pid): {name: numpy array or scalar}}``, in dump then id order. Everything is
    in memory: for a large file use :func:`iter_groups`."""
    import h5py

    out = {}
    with h5py.File(path, "r") as f:
        if format_version(f) == 2:
            per_dump = {}
            _read_format2(f, dump, per_dump)
            keys = sorted(f["dumps"], key=int) if dump is None else [str(dump)]
            for ks in keys:
                rows = per_dump.get(int(ks), {})
                for pid in f[f"dumps/{ks}/ids"][()].tolist():
                    out[(int(ks), int(pid))] = rows[int(pid)]
            return out
        stacked = layout_of(f) == "stacked"
        keys = sorted(f["dumps"], key=int) if dump is None else [str(dump)]
        for ks in keys:
            k = int(ks)
            dg = f[f"dumps/{ks}"]
            if not stacked:
                for pid in dg["ids"][()].tolist():
                    g = dg[f"particles/{pid}"]
                    rec = {name: g[name][()] for name in g}
                    rec.update({a: _scalar(v) if not isinstance(v, (str, bytes)) else _str(v)
                                for a, v in g.attrs.items()})
                    out[(k, int(pid))] = rec
                continue
            rows = {}
            for gname in dg["stacked"]:
                g = dg["stacked"][gname]
                data = {name: g[name][()] for name in g}
                ids = data.pop("ids")
                points, trusted = data.pop("points"), data.pop("trusted")
                shape, spath = _str(g.attrs["shape"]), _str(g.attrs["shape_group"])
                for j, pid in enumerate(ids.tolist()):
                    rec = {"points": points, "trusted": trusted}
                    for name in _FIELDS:
                        if name in data:
                            rec[name] = data[name][j]
                    for name, attr in _STACKED_ATTRS.items():
                        rec[attr] = _scalar(data[name][j])
                    rec["shape"] = shape
                    rec["shape_group"] = spath
                    rows[int(pid)] = rec
            for pid in dg["ids"][()].tolist():
                out[(k, int(pid))] = rows[int(pid)]
    return out
