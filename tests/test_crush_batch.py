"""The bem criteria batched by shape (BemEvaluator.many, Criteria.many; docs/breakage.md
6c): the same values as one call per particle, to rounding."""

import math

import numpy as np
import pytest

from pybsem.breakage.criteria import BemEvaluator
from pybsem.crush.evaluate import Criteria, evaluate_cycle
from pybsem.shape_template import Shape
from test_breakage_criteria import PACKED, R, T, brazil
from test_crush_evaluators import GRID, contacts, packing_dump, scaled


def same(a, b, rel=1e-12):
    """Two Criterion verdicts equal to rounding (the critical point and normal too)."""
    assert a.value == pytest.approx(b.value, rel=rel, abs=0)
    assert np.allclose(a.point, b.point, rtol=0, atol=1e-12)
    assert np.allclose(a.normal, b.normal, rtol=0, atol=1e-9)


@pytest.mark.parametrize("criterion", ["bem", "bem-paper"])
def test_many_equals_one_call_each(criterion):
    ev = BemEvaluator(scaled(1.0), 1.0, criterion, GRID)
    loads = [contacts(k, 1.0) for k in (3, 11, 11, 3)]
    loads[2] = (1.7 * loads[2][0],) + loads[2][1:]           # another load, same contacts
    one = [ev(*ld) for ld in loads]
    for a, b in zip(ev.many(loads), one):
        same(a, b)
    if criterion == "bem-paper":          # element tractions: linear in the forces
        assert one[2].value == pytest.approx(1.7 * one[1].value, rel=1e-9)
    else:                                 # Hertz patches widen as sqrt(F): less than linear
        assert one[1].value < one[2].value < 1.7 * one[1].value
    assert ev.many([]) == []
    with pytest.raises(ValueError, match="every particle needs a contact"):
        ev.many([loads[0], (np.zeros((0, 2)), np.zeros((0, 2)), [], None, None)])


def test_many_on_a_disk_with_one_role_for_all():
    ev = BemEvaluator(Shape("disk", np.zeros((1, 2)), R), T, "bem", GRID)
    loads = [(*brazil(a), "disk", None, None) for a in (math.pi / 2, 0.3, -1.1)]
    got = ev.many(loads)
    for a, ld in zip(got, loads):
        same(a, ev(*ld))
        assert a.value == pytest.approx(2 * 1500.0 / (math.pi * 2 * R * T), rel=2e-3)


@pytest.mark.parametrize("criterion", ["bem", "bem-paper"])
def test_batched_cycle_equals_the_one_by_one_cycle(criterion):
    dump = packing_dump()
    strengths = {pid: 0.0 for pid in range(1, 7)}
    strengths[4] = 1e12                                     # screened out by the bound
    runs = {}
    for batch in (False, True):
        crit = Criteria(criterion, GRID, 1.0, math.inf, batch=batch)
        runs[batch] = [evaluate_cycle(crit, dump, strengths, 0.0) for _ in range(2)]
    for (one, c1), (many, c2) in zip(runs[False], runs[True]):
        assert sorted(one) == sorted(many) == [1, 2, 3, 5, 6]
        for pid in one:
            same(many[pid], one[pid])
        for k in ("candidates", "evaluated", "screened", "solvers_built", "solves_reused"):
            assert getattr(c1, k) == getattr(c2, k), k
    assert [c.solvers_built for _, c in runs[True]] == [3, 0]
    assert [c.solves_reused for _, c in runs[True]] == [2, 5]
