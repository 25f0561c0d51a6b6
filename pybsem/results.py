"""Read a ``python -m pybsem.stress`` results file, in either HDF5 layout.

``read_results(path)`` returns ``{(dump index, particle id): {name: value}}`` with the same
names and values whichever layout (``--layout per-particle`` or ``stacked``) wrote the file:
the per-particle layout's datasets (``points``, ``trusted``, ``points_global``, ``sigma``,
``sigma_global``, ``principal``, ``angle``, ``max_principal``, as stored) and its
particle attributes (``position``, ``theta``, ``ncontacts``, ``imbalance_force``, ...,
``shape``, ``shape_index``, ``shape_group``). See ``docs/hdf5-format.md``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["read_results", "layout_of", "locate", "rotate_stress", "principal_stresses",
           "to_global", "derived"]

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


def rotate_stress(sigma: np.ndarray, theta) -> np.ndarray:
    """Rotate (m, 3) [sxx, syy, sxy] from the local to the global frame: R s R^T,
    R = R(theta)."""
    c, s = math.cos(theta), math.sin(theta)
    sxx, syy, sxy = sigma[:, 0], sigma[:, 1], sigma[:, 2]
    c2, s2, cs = c * c, s * s, c * s
    out = np.empty_like(sigma)
    out[:, 0] = c2 * sxx + s2 * syy - 2.0 * cs * sxy
    out[:, 1] = s2 * sxx + c2 * syy + 2.0 * cs * sxy
    out[:, 2] = cs * (sxx - syy) + (c2 - s2) * sxy
    return out


def principal_stresses(sigma: np.ndarray):
    """(m, 2) [sigma_1, sigma_2] (sigma_1 >= sigma_2, tension positive) and the angle (rad,
    in (-pi/2, pi/2]) of the sigma_1 direction from the x axis of sigma's frame."""
    sxx, syy, sxy = sigma[:, 0], sigma[:, 1], sigma[:, 2]
    c = 0.5 * (sxx + syy)
    r = np.hypot(0.5 * (sxx - syy), sxy)
    pr = np.column_stack([c + r, c - r])
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ang = np.where(ang <= -0.5 * np.pi, ang + np.pi, ang)
    return pr, ang


def to_global(pts, theta, s):
    """Local points (m, 2) of a particle at centroid ``s``, orientation ``theta`` -> global:
    X = s + R(theta) x."""
    c, sn = math.cos(theta), math.sin(theta)
    return np.column_stack([s[0] + c * pts[:, 0] - sn * pts[:, 1],
                            s[1] + sn * pts[:, 0] + c * pts[:, 1]])


def derived(sigma, theta, s, points, quantities):
    """Everything that is stored for one particle (computed on rank 0 only)."""
    sg = rotate_stress(sigma, theta)
    res = {"points_global": to_global(points, theta, s), "_sigma_global": sg}
    if "sigma" in quantities:
        res["sigma"] = sigma
        res["sigma_global"] = sg
    if "principal" in quantities or "max_principal" in quantities:
        pr, ang = principal_stresses(sg)
        if "principal" in quantities:
            res["principal"] = pr
            res["angle"] = ang
        if "max_principal" in quantities:
            res["max_principal"] = np.ascontiguousarray(pr[:, 0])
    return res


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
