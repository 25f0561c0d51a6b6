"""The ``point`` model's table product: the stresses of many particles' remainder loads.

``sigma = Ts @ RT`` with ``Ts`` (k, C) sparse (CSR: each particle's contacts load a few
columns of the remainder table, :func:`pybsem.bem.contact_models.point_table_loads`) and
``RT`` (C, 3m) dense (the table's stress at the points, C = 8N columns)::

    sigma[p, r] = sum_{j in row p} data[j] RT[indices[j], r]                    (1)

scipy's CSR product runs (1) row by row over all ``3m`` stresses: each particle reads its
~32 rows of ``RT`` (30 kB each at 1,261 points), ~1 MB per particle, from a 31 MB array.
Here (1) runs over blocks of ``BLOCK`` stress columns: the block of ``RT`` (C x BLOCK,
1 MiB at C = 1024) stays in the L2 cache for every particle of the batch. 1.3x faster
than scipy's per 1,024-particle batch (``bench/table_product.py``). The same sums in the
same order (j ascending) as scipy's.
"""

from __future__ import annotations

import numba
import numpy as np

from .kernels import _backend

__all__ = ["table_product"]

#: stress columns per block: C x BLOCK doubles of RT stay in L2 (1 MiB at C = 1024)
BLOCK = 128


@numba.njit(cache=True)
def _table_product_numba(indptr, indices, data, RT, out):
    """(1) over column blocks of ``RT``, into ``out`` (k, 3m), zeroed."""
    ncol = RT.shape[1]
    for r0 in range(0, ncol, BLOCK):
        r1 = min(ncol, r0 + BLOCK)
        for p in range(indptr.size - 1):
            o = out[p, r0:r1]
            for j in range(indptr[p], indptr[p + 1]):
                x, d = RT[indices[j], r0:r1], data[j]
                for r in range(r1 - r0):
                    o[r] += d * x[r]
    return out


def _table_product_csr(Ts, RT):
    """(1) with the compiled block loop."""
    RT = np.ascontiguousarray(RT, dtype=float)
    out = np.zeros((Ts.shape[0], RT.shape[1]))
    return _table_product_numba(Ts.indptr, Ts.indices, np.asarray(Ts.data, float), RT, out)


def _table_product_numpy(Ts, RT):
    """(1) by scipy's CSR product (the reference)."""
    return np.asarray(Ts @ RT)


def table_product(Ts, RT, backend="numba"):
    """``Ts @ RT`` (k, 3m) for ``Ts`` (k, C) in canonical CSR form (as
    ``scipy.sparse.csr_matrix((data, (i, j)))`` builds it: duplicates summed) and ``RT``
    (C, 3m) (module docstring, eq. 1)."""
    return _backend(backend, _table_product_csr, _table_product_numpy)(Ts, RT)
