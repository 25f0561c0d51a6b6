"""The bem criterion's evaluator cache bounded in bytes (pybsem.crush.evaluators,
docs/breakage.md 6c): its byte count against tracemalloc, the bound held, and the values
of a bounded cache (evaluators evicted and rebuilt) equal to those of an unbounded one."""

import gc
import math
import tracemalloc

import numpy as np
import pytest

from pybsem import dump as D
from pybsem.breakage.criteria import BemEvaluator
from pybsem.crush.evaluate import Criteria, evaluate_cycle
from pybsem.crush.evaluators import EvaluatorCache, check_cache_bytes, held_bytes
from pybsem.shape_template import Shape
from pybsem.shapes import paper_shapes
from test_breakage_criteria import PACKED

OCT = paper_shapes()[3]
SCALES = (1.0, 1.05, 0.95)      # three shape entries: the octagon at three sizes
GRID = 21


def scaled(s):
    return Shape(f"octagon_{round(100 * s)}", OCT.vertices * s, OCT.sphero_radius * s)


def contacts(k, s):
    """PACKED[k] on the octagon scaled by s (points on its boundary; forces s F, so the
    stresses are of the same order)."""
    f, x, roles, vert, edge = PACKED[k]
    return s * np.array(f), 1e-3 * s * np.array(x), roles, vert, edge


def packing_dump():
    """Six particles at the origin (theta 0: the local frame is the global one), ids 1-6
    of shapes 1, 1, 2, 2, 3, 3, loaded alternately by PACKED[3] and PACKED[11]."""
    shape_of = [1, 1, 2, 2, 3, 3]
    cols = {k: [] for k in ("id", "partner", "px", "py", "fx", "fy", "role", "vertex", "edge")}
    for pid, sh in enumerate(shape_of, start=1):
        f, x, roles, vert, edge = contacts(3 if pid % 2 else 11, SCALES[sh - 1])
        for j in range(len(f)):
            for key, v in zip(cols, (pid, -1 - j, x[j, 0], x[j, 1], f[j, 0], f[j, 1],
                                     roles[j], vert[j], edge[j])):
                cols[key].append(v)
    return D.ContactDump(
        shapes=[scaled(s) for s in SCALES],
        material=dict(kn=6e8, kt=1.2e7, mu=0.5, damp_normal=0.3, density=2500.0,
                      thickness=1.0),
        walls={-1: ("xlo", -1.0), -2: ("xhi", 1.0), -3: ("ylo", -1.0), -4: ("bar", 1.0)},
        particles=dict(id=list(range(1, 7)), shape=shape_of, x=[0.0] * 6, y=[0.0] * 6,
                       theta=[0.0] * 6),
        contacts=cols)


def two_cycles(max_bytes):
    """Two cycles of the criterion over the dump with the cache bounded by ``max_bytes``:
    ({pid: Criterion} of each cycle, the cycles' costs, the Criteria)."""
    dump = packing_dump()
    crit = Criteria("bem", GRID, 1.0, max_bytes)
    strengths = {pid: 0.0 for pid in range(1, 7)}        # none screened
    runs = [evaluate_cycle(crit, dump, strengths, 0.0) for _ in range(2)]
    return [r[0] for r in runs], [r[1] for r in runs], crit


def test_held_bytes_is_what_tracemalloc_counts():
    # a first evaluator compiles the kernels and fills the module-level tables
    BemEvaluator(scaled(1.1), 1.0, "bem", GRID)(*contacts(3, 1.1))
    gc.collect()
    tracemalloc.start()
    try:
        c0 = tracemalloc.get_traced_memory()[0]
        ev = BemEvaluator(OCT, 1.0, "bem", GRID)
        for k in (3, 11):
            ev(*contacts(k, 1.0))
        gc.collect()
        traced = tracemalloc.get_traced_memory()[0] - c0
    finally:
        tracemalloc.stop()
    counted = held_bytes(ev)
    # measured: 29.245 MB against 29.261 MB at grid 31 (0.05 %); 20.9 MB at grid 21
    assert counted > 1e7
    assert counted == pytest.approx(traced, rel=0.01)
    # a view is its base's bytes, counted once
    a = np.zeros(1000)
    assert held_bytes({"a": a, "b": a[10:], "c": [a[::2]]}) == 8000


def test_bounded_cache_gives_the_values_of_the_unbounded_one():
    free, cost_free, crit_free = two_cycles(math.inf)
    one = held_bytes(crit_free.cache.get(1)[0])          # an evaluator after its solves
    tiny, cost_tiny, crit_tiny = two_cycles(1.0)
    two, cost_two, crit_two = two_cycles(2.5 * one)
    for got in (tiny, two):
        for cyc in range(2):
            assert sorted(got[cyc]) == list(range(1, 7))
            for pid, c in free[cyc].items():              # the same bits
                assert got[cyc][pid].value == c.value
                assert np.array_equal(got[cyc][pid].point, c.point)
                assert np.array_equal(got[cyc][pid].normal, c.normal)
    # the values are the criterion's: against a fresh evaluator of the contacts as given
    # (the dump orders a particle's contacts by partner: sums in another order)
    for pid in (1, 4):
        s, c = SCALES[(pid - 1) // 2], free[1][pid]
        fresh = BemEvaluator(scaled(s), 1.0, "bem", GRID)(*contacts(3 if pid % 2 else 11, s))
        assert fresh.value == pytest.approx(c.value, rel=1e-13, abs=0)
        assert np.allclose(fresh.point, c.point, rtol=0, atol=1e-15)
    vals = [c.value for c in free[0].values()]
    assert min(vals) > 1e6 and len(set(vals)) == 6      # MPa-order tension, all different
    # unbounded: one evaluator per shape, reused in the second cycle
    assert [c.solvers_built for c in cost_free] == [3, 0]
    assert sum(c.evicted for c in cost_free) == 0 and len(crit_free.cache) == 3
    # 1 byte: only the evaluator in use is kept; shapes 1, 2, 3 are rebuilt every cycle
    assert [c.solvers_built for c in cost_tiny] == [3, 3]
    assert [c.evicted for c in cost_tiny] == [2, 3] and len(crit_tiny.cache) == 1
    assert [c.solves_reused for c in cost_tiny] == [3, 3]      # each second particle
    # 2.5 evaluators: two kept, never more than the bound
    assert crit_two.cache.peak <= 2.5 * one and len(crit_two.cache) == 2
    assert [c.solvers_built for c in cost_two] == [3, 3]        # LRU: 1 is gone at 3
    assert max(c.cache_bytes for c in cost_two) == crit_two.cache.peak


def test_cache_bound_and_order():
    cache = EvaluatorCache(2500)
    arrays = {i: np.zeros(125) for i in range(4)}                  # 1000 bytes each
    for i in range(3):
        cache.put(i, arrays[i])
    assert 0 not in cache and 1 in cache and 2 in cache and cache.bytes == 2000
    cache.get(1)                                                   # 2 is now the oldest
    cache.put(3, arrays[3])
    assert 2 not in cache and 1 in cache and cache.evicted == 2 and cache.peak == 2000
    big = EvaluatorCache(10)
    big.put(0, np.zeros(100))                                      # alone above the bound
    assert 0 in big and big.bytes == 800
    with pytest.raises(ValueError, match="already has an evaluator"):
        big.put(0, np.zeros(1))
    for bad in (0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="must be > 0 bytes"):
            check_cache_bytes(bad)
