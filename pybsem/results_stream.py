"""Write a stress results file of format 2 (``docs/hdf5-format.md``) batch by batch, from
one or several MPI ranks.

Format 2 stacks the particles of one shape in one dump: every per-point field is one
``(k m, c)`` array (particle-major rows, ``c`` components), every per-particle value one
``(k, ...)`` array, all chunked along the first axis. The layout of a dump is known once
the dump is read (how many particles of each shape), so rank 0 creates all of the dump's
datasets at once, with their storage allocated and never filled (``H5D_ALLOC_TIME_EARLY``,
``H5D_FILL_TIME_NEVER``), and reads back where each chunk lies in the file. Every rank
then writes the rows it computed straight to those bytes (``os.pwrite``, the aligned
bulk with ``O_DIRECT``: :mod:`pybsem._direct_io`): nothing is funnelled through rank 0,
and the file is the same, byte for byte in every dataset, whatever the number of ranks
and however the particles are batched.

:class:`DumpLayout` (picklable) is what the ranks share; :class:`RowWriter` writes rows.
"""

from __future__ import annotations

import os

import numpy as np

from ._direct_io import RangeWriter
from .results import global_points, principal_rows
from .results_kernels import global_rows
from .results_writer import (unique_group_name, write_dump_attributes,
                             write_shape_group)

__all__ = ["FORMAT_VERSION", "FIELD_COMPONENTS", "PARTICLE_FIELDS", "DumpLayout",
           "RowWriter", "create_dump_layout", "chunk_rows", "batch_arrays",
           "write_dump_index", "Format2Writer"]

FORMAT_VERSION = 2
#: per-point fields: components per point (1: a (k m,) array)
FIELD_COMPONENTS = {"sigma_global": 3, "points_global": 2, "sigma": 3, "principal": 2,
                    "angle": 1, "max_principal": 1}
#: per-particle fields: (trailing shape, dtype)
PARTICLE_FIELDS = {
    "positions": ((2,), "f8"), "theta": ((), "f8"), "ncontacts": ((), "i8"),
    "imbalance_force": ((2,), "f8"), "imbalance_force_local": ((2,), "f8"),
    "imbalance_moment": ((), "f8"), "imbalance_relative": ((), "f8"),
    "contact_force_sum": ((2,), "f8"), "contact_moment_sum": ((), "f8"),
    "shape_index": ((), "i8"), "dump_force": ((2,), "f8"), "dump_torque": ((), "f8"),
}
#: bytes of one chunk of a per-point field (the chunk holds whole particles)
CHUNK_BYTES = 2**20


def chunk_rows(m, itemsize):
    """Particles per chunk for ``m`` points of ``itemsize``-byte, 3-component rows: about
    CHUNK_BYTES per chunk of the largest field, at least one particle."""
    return int(max(1, min(4096, CHUNK_BYTES // max(1, 3 * m * itemsize))))


class _Dataset:
    """Where one early-allocated chunked dataset's rows lie in the file."""

    def __init__(self, dtype, row_shape, rows_per_chunk, offsets):
        self.dtype = np.dtype(dtype)
        self.row_shape = tuple(row_shape)
        self.rows_per_chunk = int(rows_per_chunk)      # dataset rows per chunk
        self.offsets = np.asarray(offsets, np.int64)   # file offset of each chunk
        self.row_bytes = self.dtype.itemsize * int(np.prod(self.row_shape, dtype=np.int64))


class DumpLayout:
    """The datasets of one dump: ``groups[shape key] = (group name, ids, {name: _Dataset},
    points per particle)``; the same on every rank (sent by rank 0)."""

    def __init__(self, k):
        self.k = k
        self.groups = {}


def _create(g, name, shape, dtype, chunk):
    """An uncompressed chunked dataset whose chunks are allocated now and never filled;
    returns the file offset of every chunk, in chunk order."""
    import h5py

    space = h5py.h5s.create_simple(tuple(shape))
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_chunk(tuple(chunk))
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    tid = h5py.h5t.py_create(np.dtype(dtype))
    dsid = h5py.h5d.create(g.id, name.encode(), tid, space, dcpl=dcpl)
    n = dsid.get_num_chunks()
    offsets = np.full(n, -1, np.int64)

    def found(info):  # one pass over the chunk index (get_chunk_info(i) walks it anew)
        offsets[info.chunk_offset[0] // chunk[0]] = info.byte_offset

    dsid.chunk_iter(found)
    dsid.close()
    if n and offsets.min() < 0:  # pragma: no cover - early allocation places every chunk
        raise RuntimeError(f"dataset {name!r}: a chunk without storage")
    return offsets


def create_dump_layout(f, dg, k, groups, precision):
    """Create in the open dump group ``dg`` the stacked group of every shape of the dump:
    ``groups`` = [(shape key, group name, shape path, ids, m points, fields)] with
    ``fields`` the per-point field names to store. Returns the :class:`DumpLayout`."""
    lay = DumpLayout(k)
    sroot = dg.create_group("stacked")
    ftype = np.dtype(precision)
    for key, gname, spath, ids, m, fields in groups:
        g = sroot.create_group(gname)
        sp = f[spath]
        g["points"] = sp["points"]      # hard links: the same local points per particle
        g["trusted"] = sp["trusted"]
        g["ids"] = np.asarray(ids, np.int64)
        g.attrs["shape"] = sp.attrs["name"]
        g.attrs["shape_group"] = spath
        g.attrs["points_per_particle"] = int(m)
        n = len(ids)
        per = min(chunk_rows(m, ftype.itemsize), max(1, n))
        dsets = {}
        for name in fields:
            c = FIELD_COMPONENTS[name]
            shape = (n * m,) if c == 1 else (n * m, c)
            chunk = (per * m,) if c == 1 else (per * m, c)
            dsets[name] = _Dataset(ftype, shape[1:], per * m,
                                   _create(g, name, shape, ftype, chunk))
        for name, (tail, dt) in PARTICLE_FIELDS.items():
            dsets[name] = _Dataset(dt, tail, per,
                                   _create(g, name, (n,) + tail, dt, (per,) + tail))
        lay.groups[key] = (gname, np.asarray(ids, np.int64), dsets, int(m))
    return lay


class RowWriter:
    """Writes rows of the early-allocated datasets of a :class:`DumpLayout` straight into
    the (temporary) results file, on any rank; the rows of consecutive chunks that lie
    end to end in the file go in one write, whose aligned middle bypasses the page cache
    (:mod:`pybsem._direct_io`) unless ``direct`` is false."""

    def __init__(self, path, direct=True):
        self.out = RangeWriter(path, direct=direct)

    def write(self, ds: _Dataset, row0, data):
        """Rows ``row0 ...`` of ``ds`` (``data`` of shape (rows,) + row shape)."""
        a = np.ascontiguousarray(data, dtype=ds.dtype)
        n = a.shape[0]
        if a.shape[1:] != ds.row_shape:
            raise ValueError(f"rows of shape {a.shape[1:]}, the dataset has {ds.row_shape}")
        buf = memoryview(a.reshape(-1).view(np.uint8))
        per, rb = ds.rows_per_chunk, ds.row_bytes
        start = None     # the pending run of bytes: buffer start, file offset, length
        r = 0
        while r < n:
            j, within = divmod(row0 + r, per)
            take = min(n - r, per - within)
            off = int(ds.offsets[j]) + within * rb
            if start is not None and start[1] + start[2] == off:
                start[2] += take * rb
            else:
                if start is not None:
                    self.out.pwrite(buf[start[0]:start[0] + start[2]], start[1])
                start = [r * rb, off, take * rb]
            r += take
        if start is not None:
            self.out.pwrite(buf[start[0]:start[0] + start[2]], start[1])

    def close(self):
        self.out.close()


def batch_arrays(d, pids, results, points, fields, precision):
    """The rows of one batch: ``{dataset name: array}`` of the per-point fields
    (``(k m, c)`` in ``precision``) and the per-particle values, from the dump ``d``, the
    particle ids and their results ``(sigma (k, m, 3) local, [imbalance dict] * k)`` at
    the shape's local ``points`` (m, 2)."""
    k, m = len(pids), points.shape[0]
    rows = d.rows_of(pids)
    P = d.particles
    th = P["theta"][rows]
    pos = np.column_stack([P["x"][rows], P["y"][rows]])
    sig = np.asarray(results[0], float).reshape(k, m, 3)
    out = {}
    principal = {"principal", "angle", "max_principal"} & set(fields)
    # the global tensor (and points): rounded once, straight into the stored type (the
    # principal values are derived from the float64 tensor)
    sg, pg = global_rows(sig, points, pos, th, np.float64 if principal else precision,
                         with_points="points_global" in fields)
    out["sigma_global"] = sg
    if pg is not None:
        out["points_global"] = pg
    if "sigma" in fields:
        out["sigma"] = sig
    if principal:
        p = principal_rows(sg)
        out.update(principal=p[..., :2], angle=p[..., 2], max_principal=p[..., 0])
    out = {n: np.asarray(v, precision).reshape((k * m,) + v.shape[2:])
           for n, v in out.items() if n in fields}
    imbs = results[1]
    f_loc = np.array([np.asarray(i["force"], float) for i in imbs]).reshape(k, 2)
    cf_loc = np.array([np.asarray(i["contact_force"], float) for i in imbs]).reshape(k, 2)

    def glob(v):  # a local vector per particle -> global
        return global_points(v[:, None, :], np.zeros((k, 2)), th)[:, 0, :]

    out.update(
        positions=pos, theta=th,
        ncontacts=P["ncontacts"][rows], imbalance_force=glob(f_loc),
        imbalance_force_local=f_loc,
        imbalance_moment=np.array([float(i["moment"]) for i in imbs]),
        imbalance_relative=np.array([float(i["relative"]) for i in imbs]),
        contact_force_sum=glob(cf_loc),
        contact_moment_sum=np.array([float(i["contact_moment"]) for i in imbs]),
        shape_index=P["shape"][rows], dump_force=np.column_stack([P["fx"][rows], P["fy"][rows]]),
        dump_torque=P["torque"][rows])
    return out


def write_dump_index(dg, plan_groups, group_names, skipped):
    """``/dumps/<k>``: ``ids`` (ascending), ``skipped_ids`` and the index ``group``,
    ``row`` into the attribute ``groups`` (``plan_groups``: {key: ids}, in group order)."""
    import h5py

    loc = {}
    for gi, ids in enumerate(plan_groups.values()):
        for j, pid in enumerate(ids):
            loc[pid] = (gi, j)
    order = sorted(loc)
    dg["ids"] = np.array(order, dtype=np.int64)
    dg["skipped_ids"] = np.array(skipped, dtype=np.int64)
    dg["group"] = np.array([loc[p][0] for p in order], dtype=np.int32)
    dg["row"] = np.array([loc[p][1] for p in order], dtype=np.int64)
    dg.attrs["groups"] = np.array(group_names, dtype=h5py.string_dtype())


class Format2Writer:
    """The format-2 part of a run: rank 0 adds each dump's groups (:meth:`begin_dump`),
    every rank writes its rows (:meth:`write_rows`) into the temporary file ``tmp``.

    A batch's rows are written by one background thread while the next batch is computed
    (``os.pwrite`` releases the GIL); at most one batch is in flight, so the rows held in
    memory are at most two batches'. A failed write is raised by the next
    :meth:`write_rows`, :meth:`begin_dump` or :meth:`close`."""

    def __init__(self, tmp, fields, precision, direct_io=True):
        self.tmp, self.fields, self.precision = tmp, list(fields), np.dtype(precision)
        self.direct_io = bool(direct_io)
        self.shape_paths, self.used = {}, set()
        self.rows = None
        self._pool = None
        self._pending = None

    def begin_dump(self, k, path, d, groups, skipped, metas):
        """Rank 0: the new shapes' groups, ``/dumps/<k>`` with its index and its stacked
        groups, storage allocated (``groups`` = {shape key: ids}, ``metas`` = {shape key:
        ShapeMeta}). Returns the :class:`DumpLayout` for every rank."""
        import h5py

        self.drain()
        with h5py.File(self.tmp, "a") as f:
            root = f.require_group("shapes")
            for key in groups:
                if key not in self.shape_paths:
                    name = unique_group_name(metas[key].shape.name, self.used)
                    self.shape_paths[key] = write_shape_group(root, name, metas[key])
            dg = f.require_group("dumps").create_group(str(k))
            write_dump_attributes(dg, path, d)
            names = [self.shape_paths[key].rsplit("/", 1)[-1] for key in groups]
            write_dump_index(dg, groups, names, skipped)
            spec = [(key, name, self.shape_paths[key], ids, metas[key].points.shape[0],
                     self.fields) for (key, ids), name in zip(groups.items(), names)]
            return create_dump_layout(f, dg, k, spec, self.precision)

    def write_rows(self, layout, d, key, row0, pids, results, points):
        """The rows ``row0 ...`` of shape ``key``'s group: particles ``pids`` with their
        ``(sigma, imbalance)`` results."""
        if self.rows is None:
            from concurrent.futures import ThreadPoolExecutor

            self.rows = RowWriter(self.tmp, direct=self.direct_io)
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="pybsem-rows")
        _, _, dsets, m = layout.groups[key]
        arrays = batch_arrays(d, pids, results, points, self.fields, self.precision)
        jobs = [(dsets[name], row0 * m if name in FIELD_COMPONENTS else row0, a)
                for name, a in arrays.items()]
        self.drain()
        self._pending = self._pool.submit(self._write, jobs)

    def _write(self, jobs):
        for ds, row, a in jobs:
            self.rows.write(ds, row, a)

    def drain(self):
        """Wait for the batch in flight; raise its error, if any."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def close(self):
        try:
            self.drain()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None
            if self.rows is not None:
                self.rows.close()
                self.rows = None
