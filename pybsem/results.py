"""Read a ``python -m pybsem.stress`` results file, in either HDF5 layout.

``read_results(path)`` returns ``{(dump index, particle id): {name: value}}`` with the same
names and values whichever layout (``--layout per-particle`` or ``stacked``) wrote the file:
the per-particle layout's datasets (``points``, ``trusted``, ``points_global``, ``sigma``,
``sigma_global``, ``principal``, ``angle``, ``max_principal``, as stored) and its
particle attributes (``position``, ``theta``, ``ncontacts``, ``imbalance_force``, ...,
``shape``, ``shape_index``, ``shape_group``). See ``docs/hdf5-format.md``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["read_results", "layout_of", "locate"]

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


def _str(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def layout_of(f) -> str:
    """``"stacked"`` or ``"per-particle"`` for an open h5py File."""
    return _str(f.attrs.get("layout", "per-particle"))


def locate(f, dump, pid):
    """Stacked layout: the group (h5py Group) and row of particle ``pid`` of dump ``dump``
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


def read_results(path, dump=None):
    """Every stored particle of the file (or of dump index ``dump`` only):
    ``{(k, pid): {name: numpy array or scalar}}``, in dump then id order."""
    import h5py

    out = {}
    with h5py.File(path, "r") as f:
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
