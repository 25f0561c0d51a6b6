"""Write a stress results file (``docs/hdf5-format.md``): the per-particle layout (one
group per particle) or the stacked layout (one group per dump and shape)."""

from __future__ import annotations

import math
import os

import numpy as np

from . import __version__
from . import dump as _dump
from ._files import atomic_output
from .stress_operator import shape_key

__all__ = ["write_format1", "HDF5_FORMAT_VERSION"]

HDF5_FORMAT_VERSION = 1


def write_format1(path, args, command, paths, dumps, tasks, results, ops, skipped, quantities,
                nranks, elapsed):
    import h5py

    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            A = f.attrs
            A["format"] = "pybsem stress results"
            A["format_version"] = HDF5_FORMAT_VERSION
            A["pybsem_version"] = __version__
            A["dump_format_version"] = _dump.FORMAT_VERSION
            A["shear_modulus"] = float(args.shear_modulus)
            A["poisson"] = float(args.poisson)
            A["plane"] = args.plane
            any_op = next(iter(ops.values()), None)
            A["scheme"] = any_op.scheme if any_op is not None else (args.scheme or "default")
            A["units"] = "SI (Pa, m)"
            A["sign_convention"] = "tension positive"
            A["stress_components"] = np.array(["sigma_xx", "sigma_yy", "sigma_xy"], dtype="S")
            A["sources"] = np.array([os.path.abspath(p) for p in paths], dtype=h5py.string_dtype())
            A["timesteps"] = np.array([d.timestep for d in dumps], dtype=np.int64)
            A["times"] = np.array([d.time for d in dumps], dtype=np.float64)
            A["quantities"] = ",".join(quantities)
            A["points"] = args.points
            A["grid"] = int(args.grid)
            A["line_angle_deg"] = float(args.line_angle)
            A["trusted_only"] = bool(args.trusted_only)
            if args.element_length:
                A["element_length"] = float(args.element_length)
            A["element_length_rule"] = ("sphero_radius" if args.element_length is None
                                        else "fixed")
            A["disk_elements"] = int(args.disk_elements)
            A["n_particles"] = len(results)
            A["mpi_ranks"] = int(nranks)
            A["elapsed_s"] = float(elapsed)
            A["command"] = command
            if args.layout == "stacked":
                A["layout"] = "stacked"  # absent: the per-particle layout

            # shapes: the fixed evaluation points, once per distinct shape
            sg_root = f.create_group("shapes")
            shape_paths = {}
            used = set()
            for key, op in ops.items():
                name = op.shape.name
                gname, j = name, 2
                while gname in used:
                    gname, j = f"{name}_{j}", j + 1
                used.add(gname)
                g = sg_root.create_group(gname)
                g["vertices"] = op.shape.vertices
                g["points"] = op.points
                g["trusted"] = op.trusted
                g["element_midpoints"] = op.element_midpoints
                g["element_normals"] = op.element_normals
                g["element_lengths"] = op.element_lengths
                g.attrs["name"] = name
                g.attrs["sphero_radius"] = op.shape.sphero_radius
                g.attrs["is_disk"] = op.shape.is_disk
                g.attrs["n_elements"] = op.n_elements
                g.attrs["area"] = op.shape.area
                g.attrs["bounding_radius"] = op.shape.bounding_radius
                g.attrs["circularity"] = op.shape.circularity
                shape_paths[key] = g.name

            dg_root = f.create_group("dumps")
            by_dump = {}
            for i, (k, pid) in enumerate(tasks):
                by_dump.setdefault(k, []).append((i, pid))
            for k, d in enumerate(dumps):
                dg = dg_root.create_group(str(k))
                dg.attrs["path"] = os.path.abspath(paths[k])
                dg.attrs["timestep"] = d.timestep
                dg.attrs["time"] = d.time
                dg.attrs["dump_format_version"] = d.version
                for q, v in d.quasistatic.items():
                    dg.attrs[f"quasistatic_{q}"] = v
                for m, v in d.material.items():
                    dg.attrs[f"material_{m}"] = v
                dg.attrs["thickness"] = d.material.get("thickness", 1.0)
                dg.attrs["walls"] = np.array(
                    [f"{pt} {nm} {pos!r}" for pt, (nm, pos) in sorted(d.walls.items(),
                                                                     reverse=True)],
                    dtype=h5py.string_dtype())
                if args.layout == "stacked":
                    _write_stacked(dg, d, by_dump.get(k, []), results, shape_paths, f)
                    continue
                pg = dg.create_group("particles")
                done_ids, skipped_ids = [], []
                for i, pid in by_dump.get(k, []):
                    shape = d.shape_of(pid)
                    key = shape_key(shape)
                    if i not in results:
                        skipped_ids.append(pid)
                        continue
                    sigma, imb, derived = results[i]
                    row = d.particle(pid)
                    theta = row["theta"]
                    g = pg.create_group(str(pid))
                    sp = f[shape_paths[key]]
                    g["points"] = sp["points"]  # hard links: same data for a shape
                    g["trusted"] = sp["trusted"]
                    for name in ("points_global", "sigma", "sigma_global", "principal",
                                 "angle", "max_principal"):
                        if name in derived:
                            g[name] = derived[name]
                    c, s = math.cos(theta), math.sin(theta)

                    def glob(v):
                        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

                    g.attrs["imbalance_force"] = glob(imb["force"])
                    g.attrs["imbalance_force_local"] = np.asarray(imb["force"], float)
                    g.attrs["imbalance_moment"] = float(imb["moment"])
                    g.attrs["imbalance_relative"] = float(imb["relative"])
                    g.attrs["contact_force_sum"] = glob(imb["contact_force"])
                    g.attrs["contact_moment_sum"] = float(imb["contact_moment"])
                    g.attrs["shape"] = shape.name
                    g.attrs["shape_index"] = int(row["shape"])
                    g.attrs["shape_group"] = shape_paths[key]
                    g.attrs["position"] = np.array([row["x"], row["y"]])
                    g.attrs["theta"] = theta
                    g.attrs["ncontacts"] = int(row["ncontacts"])
                    g.attrs["dump_force"] = np.array([row["fx"], row["fy"]])
                    g.attrs["dump_torque"] = row["torque"]
                    done_ids.append(pid)
                dg["ids"] = np.array(done_ids, dtype=np.int64)
                dg["skipped_ids"] = np.array(skipped_ids, dtype=np.int64)


#: the per-particle datasets, stacked (k, m, ...) in the stacked layout when present
_STACKED_FIELDS = ("points_global", "sigma", "sigma_global", "principal", "angle",
                   "max_principal")


def _write_stacked(dg, d, items, results, shape_paths, f):
    """The stacked layout of one dump (docs/hdf5-format.md): ``dg/stacked/<shape group>``
    with (k, ...) arrays, rows in the order of ``dg/ids``, and the index ``dg/group``,
    ``dg/row`` (per id of ``dg/ids``) into ``dg.attrs["groups"]``."""
    import h5py

    done, skipped = [], []
    per_shape = {}  # shape key -> [(pid, result, dump row)]
    for i, pid in items:
        if i not in results:
            skipped.append(pid)
            continue
        key = shape_key(d.shape_of(pid))
        per_shape.setdefault(key, []).append((pid, results[i], d.particle(pid)))
        done.append(pid)
    sroot = dg.create_group("stacked")
    names = []
    loc = {}
    for key, rows in per_shape.items():
        spath = shape_paths[key]
        gname = spath.rsplit("/", 1)[-1]
        g = sroot.create_group(gname)
        names.append(gname)
        sp = f[spath]
        g["points"] = sp["points"]  # hard links, as in the per-particle layout
        g["trusted"] = sp["trusted"]
        ids = np.array([r[0] for r in rows], dtype=np.int64)
        g["ids"] = ids
        for j, pid in enumerate(ids.tolist()):
            loc[pid] = (len(names) - 1, j)
        ders = [r[1][2] for r in rows]
        for name in _STACKED_FIELDS:
            if name in ders[0]:
                g[name] = np.stack([der[name] for der in ders])
        th = np.array([r[2]["theta"] for r in rows], dtype=float)
        # math.cos / math.sin per particle: bit for bit the per-particle layout's numbers
        c = np.array([math.cos(t) for t in th.tolist()])
        s = np.array([math.sin(t) for t in th.tolist()])

        def glob(v):  # (k, 2) local -> global, as the per-particle layout does it
            v = np.asarray(v, float)
            return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]])

        imbs = [r[1][1] for r in rows]
        f_loc = np.array([np.asarray(m["force"], float) for m in imbs]).reshape(-1, 2)
        cf_loc = np.array([np.asarray(m["contact_force"], float) for m in imbs]).reshape(-1, 2)
        g["imbalance_force"] = glob(f_loc)
        g["imbalance_force_local"] = f_loc
        g["imbalance_moment"] = np.array([float(m["moment"]) for m in imbs])
        g["imbalance_relative"] = np.array([float(m["relative"]) for m in imbs])
        g["contact_force_sum"] = glob(cf_loc)
        g["contact_moment_sum"] = np.array([float(m["contact_moment"]) for m in imbs])
        g["shape_index"] = np.array([int(r[2]["shape"]) for r in rows], dtype=np.int64)
        g["positions"] = np.array([[r[2]["x"], r[2]["y"]] for r in rows], dtype=float)
        g["theta"] = th
        g["ncontacts"] = np.array([int(r[2]["ncontacts"]) for r in rows], dtype=np.int64)
        g["dump_force"] = np.array([[r[2]["fx"], r[2]["fy"]] for r in rows], dtype=float)
        g["dump_torque"] = np.array([r[2]["torque"] for r in rows], dtype=float)
        g.attrs["shape"] = d.shape_of(rows[0][0]).name
        g.attrs["shape_group"] = spath
    order = sorted(done)
    dg["ids"] = np.array(order, dtype=np.int64)
    dg["skipped_ids"] = np.array(skipped, dtype=np.int64)
    dg["group"] = np.array([loc[p][0] for p in order], dtype=np.int32)
    dg["row"] = np.array([loc[p][1] for p in order], dtype=np.int64)
    dg.attrs["groups"] = np.array(names, dtype=h5py.string_dtype())
