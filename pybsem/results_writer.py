"""Write a stress results file (``docs/hdf5-format.md``): the parts both formats share (the
root attributes, the ``/shapes`` groups, the dump groups' attributes) and the format-1
per-particle layout (``--layout per-particle``: one group per particle, float64, written at
the end of the run). Format 2 is written batch by batch by :mod:`pybsem.results_stream`."""

from __future__ import annotations

import math
import os

import numpy as np

from . import __version__
from . import dump as _dump
from .results import derived

__all__ = ["write_root_attributes", "write_run_attributes", "write_shape_group",
           "write_dump_attributes", "unique_group_name", "write_format1"]


def write_root_attributes(f, opts, format_version, quantities, command, nranks):
    """The run's attributes of ``/`` (``opts``: the command's options namespace)."""
    A = f.attrs
    A["format"] = "pybsem stress results"
    A["format_version"] = int(format_version)
    A["pybsem_version"] = __version__
    A["dump_format_version"] = _dump.FORMAT_VERSION
    A["shear_modulus"] = float(opts.shear_modulus)
    A["poisson"] = float(opts.poisson)
    A["plane"] = opts.plane
    A["units"] = "SI (Pa, m)"
    A["sign_convention"] = "tension positive"
    A["stress_components"] = np.array(["sigma_xx", "sigma_yy", "sigma_xy"], dtype="S")
    A["quantities"] = ",".join(quantities)
    A["points"] = opts.points
    A["grid"] = int(opts.grid)
    A["line_angle_deg"] = float(opts.line_angle)
    A["trusted_only"] = bool(opts.trusted_only)
    if opts.element_length:
        A["element_length"] = float(opts.element_length)
    A["element_length_rule"] = "sphero_radius" if opts.element_length is None else "fixed"
    A["disk_elements"] = int(opts.disk_elements)
    A["mpi_ranks"] = int(nranks)
    A["command"] = command


def write_run_attributes(f, dumps_info, solver, n_particles, elapsed, R_star=None):
    """The attributes of ``/`` known at the end: the dumps (path, timestep, time), the
    BEM's scheme and load model (of ``solver``, one of the run's), the particle count, the
    wall time; ``R_star`` the hertz model's effective radius if one was given for every
    shape."""
    import h5py

    A = f.attrs
    A["scheme"] = solver.scheme
    A["load_model"] = solver.load_model
    if solver.load_model == "hertz":
        A["mu"] = float(solver.mu)
        if R_star is not None:
            A["R_star"] = float(R_star)
    A["sources"] = np.array([os.path.abspath(p) for p, _, _ in dumps_info],
                            dtype=h5py.string_dtype())
    A["timesteps"] = np.array([t for _, t, _ in dumps_info], dtype=np.int64)
    A["times"] = np.array([t for _, _, t in dumps_info], dtype=np.float64)
    A["n_particles"] = int(n_particles)
    A["elapsed_s"] = float(elapsed)


def unique_group_name(name, used):
    """``name``, or ``name_2``, ``name_3``, ... if taken (``used`` is updated)."""
    gname, j = name, 2
    while gname in used:
        gname, j = f"{name}_{j}", j + 1
    used.add(gname)
    return gname


def write_shape_group(root, gname, meta):
    """``/shapes/<gname>``: a shape's vertices, evaluation points and BEM elements
    (``meta``: a :class:`pybsem.stress_operator.ShapeMeta`). Returns its path."""
    g = root.create_group(gname)
    g["vertices"] = meta.shape.vertices
    g["points"] = meta.points
    g["trusted"] = meta.trusted
    g["element_midpoints"] = meta.element_midpoints
    g["element_normals"] = meta.element_normals
    g["element_lengths"] = meta.element_lengths
    g.attrs["name"] = meta.shape.name
    g.attrs["sphero_radius"] = meta.shape.sphero_radius
    g.attrs["is_disk"] = meta.shape.is_disk
    g.attrs["n_elements"] = meta.n_elements
    g.attrs["area"] = meta.shape.area
    g.attrs["bounding_radius"] = meta.shape.bounding_radius
    g.attrs["circularity"] = meta.shape.circularity
    return g.name


def write_dump_attributes(dg, path, d):
    """The attributes of ``/dumps/<k>``: the dump's path, step, time, flags, material and
    walls."""
    import h5py

    dg.attrs["path"] = os.path.abspath(path)
    dg.attrs["timestep"] = d.timestep
    dg.attrs["time"] = d.time
    dg.attrs["dump_format_version"] = d.version
    for q, v in d.quasistatic.items():
        dg.attrs[f"quasistatic_{q}"] = v
    for m, v in d.material.items():
        dg.attrs[f"material_{m}"] = v
    dg.attrs["thickness"] = d.material.get("thickness", 1.0)
    dg.attrs["walls"] = np.array(
        [f"{pt} {nm} {pos!r}" for pt, (nm, pos) in sorted(d.walls.items(), reverse=True)],
        dtype=h5py.string_dtype())


def _particle_group(pg, sp, spath, pid, d, sigma, imb, quantities):
    row = d.particle(pid)
    theta = row["theta"]
    g = pg.create_group(str(pid))
    g["points"] = sp["points"]  # hard links: same data for a shape
    g["trusted"] = sp["trusted"]
    der = derived(sigma, theta, (float(row["x"]), float(row["y"])), sp["points"][()],
                  quantities)
    for name in ("points_global", "sigma", "sigma_global", "principal", "angle",
                 "max_principal"):
        if name in der:
            g[name] = der[name]
    c, s = math.cos(theta), math.sin(theta)

    def glob(v):
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

    g.attrs["imbalance_force"] = glob(imb["force"])
    g.attrs["imbalance_force_local"] = np.asarray(imb["force"], float)
    g.attrs["imbalance_moment"] = float(imb["moment"])
    g.attrs["imbalance_relative"] = float(imb["relative"])
    g.attrs["contact_force_sum"] = glob(imb["contact_force"])
    g.attrs["contact_moment_sum"] = float(imb["contact_moment"])
    g.attrs["shape"] = d.shape_of(pid).name
    g.attrs["shape_index"] = int(row["shape"])
    g.attrs["shape_group"] = spath
    g.attrs["position"] = np.array([row["x"], row["y"]])
    g.attrs["theta"] = theta
    g.attrs["ncontacts"] = int(row["ncontacts"])
    g.attrs["dump_force"] = np.array([row["fx"], row["fy"]])
    g.attrs["dump_torque"] = row["torque"]


def write_format1(f, dumps, results, spath_of, quantities):
    """The format-1 per-particle ``/dumps`` of an open file whose root attributes and
    ``/shapes`` are written: ``dumps`` = [(k, path, dump, selected ids)], ``results`` =
    {(k, pid): (sigma, imbalance dict)}, ``spath_of(dump, pid)`` the particle's /shapes
    group."""
    dg_root = f.require_group("dumps")
    for k, path, d, selected in dumps:
        dg = dg_root.create_group(str(k))
        write_dump_attributes(dg, path, d)
        pg = dg.create_group("particles")
        done_ids, skipped_ids = [], []
        for pid in selected:
            if (k, pid) not in results:
                skipped_ids.append(pid)
                continue
            spath = spath_of(d, pid)
            sigma, imb = results[(k, pid)]
            _particle_group(pg, f[spath], spath, pid, d, sigma, imb, quantities)
            done_ids.append(pid)
        dg["ids"] = np.array(done_ids, dtype=np.int64)
        dg["skipped_ids"] = np.array(skipped_ids, dtype=np.int64)
