"""pybsem.bem.table_product: the blocked compiled product equals scipy's CSR product bit for
bit (the same sums in the same order), with empty rows, duplicates summed at construction,
and a column count that is not a multiple of the block."""
import numpy as np
import scipy.sparse as sp

from pybsem.bem import table_product as TP


def test_blocked_product_equals_scipy_bitwise():
    rng = np.random.default_rng(7)
    k, C, m3 = 37, 96, 3 * TP.BLOCK + 17
    rows = np.repeat(np.arange(k), 9)
    keep = rows % 5 != 3                         # some particles without contacts
    rows = rows[keep]
    cols = rng.integers(0, C, rows.size)
    cols[::7] = cols[1::7][: cols[::7].size]     # duplicates, summed by the constructor
    vals = rng.standard_normal(rows.size) * 10.0 ** rng.integers(-6, 7, rows.size)
    Ts = sp.csr_matrix((vals, (rows, cols)), shape=(k, C))
    R = np.asfortranarray(rng.standard_normal((m3, C)))   # as the solver caches it
    ref = np.asarray(Ts @ R.T)
    for backend in ("numba", "numpy"):
        got = TP.table_product(Ts, R.T, backend)
        assert got.shape == (k, m3) and np.array_equal(got, ref), backend
    assert not np.any(ref[3::5])                 # the empty rows stay zero
    dense = Ts.toarray() @ R.T                   # a second method: the dense product
    assert np.allclose(ref, dense, rtol=1e-12, atol=1e-12 * np.abs(dense).max())
