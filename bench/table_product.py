#!/usr/bin/env python3
"""The ``point`` model's table product (pybsem.bem.table_product) against scipy's CSR
product, one process and two at once, side by side.

A batch of 1,024 particles with 32 table loads each (four contacts, eight columns) on a
table of 1,024 columns (128 elements) at 1,261 points (3,783 stress rows), as in the
stress command at the default grid: CPU time per batch, the smallest of 20 calls, for each
back end; then the same with two such processes running at once (as two ranks do).

    OMP_NUM_THREADS=1 python bench/table_product.py
"""
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def one(backend):
    import numpy as np
    import scipy.sparse as sp

    from pybsem.bem.table_product import table_product

    rng = np.random.default_rng(1)
    k, C, m3 = 1024, 1024, 3 * 1261
    rows = np.repeat(np.arange(k), 32)
    Ts = sp.csr_matrix((rng.standard_normal(rows.size), (rows, rng.integers(0, C, rows.size))),
                       shape=(k, C))
    R = np.asfortranarray(rng.standard_normal((m3, C)))     # as the solver caches it
    table_product(Ts, R.T, backend)
    best = float("inf")
    for _ in range(20):
        t = time.perf_counter()
        table_product(Ts, R.T, backend)
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--one"]:
        print(one(argv[1]))
        return
    env = dict(os.environ, OMP_NUM_THREADS="1")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
          f"{os.getloadavg()[0]:.1f}; ms per 1,024-particle batch (the smallest of 20 calls)")
    print("| back end | alone | two processes at once |")
    print("|---|---|---|")
    for backend in ("numpy", "numba", "numpy", "numba"):
        cmd = [sys.executable, __file__, "--one", backend]
        alone = float(subprocess.run(cmd, capture_output=True, text=True, env=env,
                                     check=True).stdout)
        ps = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
              for _ in range(2)]
        both = [float(p.communicate()[0]) for p in ps]
        name = "scipy CSR" if backend == "numpy" else "blocked (numba)"
        print(f"| {name} | {1e3 * alone:.0f} | {1e3 * both[0]:.0f}, {1e3 * both[1]:.0f} |",
              flush=True)
    print(f"load {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
