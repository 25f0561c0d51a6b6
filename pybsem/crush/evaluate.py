"""The criterion of every candidate particle of a dump, divided among the MPI ranks
(docs/breakage.md 6c).

Particle ``pid`` is evaluated on rank ``pid % K`` (a particle keeps its id over the cycles,
so its shape's BEM solver is built on one rank and reused there); the verdicts are
gathered on every rank, so every rank splits the same particles. The value of a particle
is computed by one rank from the dump every rank reads, hence the same bits as on one
rank. BEM evaluators are cached by shape index in a cache bounded in bytes
(:class:`~pybsem.crush.evaluators.EvaluatorCache`, ``max_bytes`` per rank); the time spent
building them (new or evicted shapes), the solves of cached ones and the evictions are
counted per cycle (:class:`CycleCost`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..breakage.criteria import BEM_CRITERIA, BemEvaluator, characteristic_stress
from .evaluators import DEFAULT_CACHE_BYTES, EvaluatorCache

__all__ = ["Criteria", "CycleCost", "evaluate_cycle"]


@dataclass
class CycleCost:
    """One cycle's criterion work, summed over the ranks (``wall`` the slowest rank's)."""

    candidates: int = 0         # particles with contacts above the comminution limit
    evaluated: int = 0          # criterion values computed (BEM solves for bem)
    screened: int = 0           # skipped by the bound (bem)
    solvers_built: int = 0      # BEM solvers of shapes new on their rank (or evicted)
    build_seconds: float = 0.0  # building them (operators, factorisation, points)
    solves_reused: int = 0      # BEM solves with a solver built in an earlier call
    solve_seconds: float = 0.0  # the BEM solves and stress evaluations
    wall: float = 0.0           # the slowest rank's time in the criterion
    evicted: int = 0            # evaluators evicted from the bounded cache
    cache_bytes: int = 0        # the most bytes a rank's evaluator cache held

    def add(self, other):
        for k in ("candidates", "evaluated", "screened", "solvers_built", "build_seconds",
                  "solves_reused", "solve_seconds", "evicted"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        self.wall = max(self.wall, other.wall)
        self.cache_bytes = max(self.cache_bytes, other.cache_bytes)
        return self

    def as_dict(self):
        return dict(self.__dict__)


class Criteria:
    """The criterion of a particle of a dump; the BEM criteria's evaluators
    (:class:`~pybsem.breakage.criteria.BemEvaluator`: solver, points, bound) cached by shape
    index, at most ``max_bytes`` of them (``inf``: no bound; an evicted one is rebuilt
    when its shape comes again). ``batch``: :meth:`many` evaluates a cycle's particles of
    one shape through :meth:`BemEvaluator.many
    <pybsem.breakage.criteria.BemEvaluator.many>` (one ``stress_many`` product for their
    coarse points) instead of one call each; the values are the same to rounding."""

    def __init__(self, criterion, grid, thickness, max_bytes=DEFAULT_CACHE_BYTES,
                 batch=True):
        self.criterion, self.grid, self.t = criterion, int(grid), float(thickness)
        self.bem = criterion in BEM_CRITERIA
        self.batch = bool(batch)
        self.cache = EvaluatorCache(max_bytes)
        self.cost = CycleCost()

    def _evaluator(self, index, shape):
        got = self.cache.get(index)
        if got is None:
            t0 = time.perf_counter()
            got = self.cache.put(index, BemEvaluator(shape, self.t, self.criterion, self.grid))
            self.cost.solvers_built += 1
            self.cost.build_seconds += time.perf_counter() - t0
        return got

    def __call__(self, dump, pid, strength):
        """The :class:`~pybsem.breakage.criteria.Criterion` of particle ``pid``, or None
        (no contact, or screened out by the bound)."""
        c = dump.local_frame(pid)
        shape = c.shape
        if len(c) == 0:
            return None
        if not self.bem:
            self.cost.evaluated += 1
            return characteristic_stress(self.criterion, c.forces, c.points, shape.area, self.t)
        index = int(dump.particle(pid)["shape"])
        got = self._evaluator(index, shape)
        ev = got[0]
        if ev.bound(c.forces, c.points) < strength:
            self.cost.screened += 1
            return None
        t0 = time.perf_counter()
        crit = ev(c.forces, c.points, list(c.role), c.vertex, c.edge)
        self._count_solves(got, index, 1, time.perf_counter() - t0)
        return crit

    def _count_solves(self, got, index, n, dt):
        """``n`` particles of shape ``index`` evaluated in ``dt`` seconds by the evaluator
        ``got = [evaluator, used]``: the first solve of a shape builds the solver's lazy
        operators, so it counts as building, the others as reusing it."""
        used = got[1]
        self.cost.evaluated += n
        self.cost.solves_reused += n - (0 if used else 1)
        if used:
            self.cost.solve_seconds += dt
        else:
            self.cost.build_seconds += dt
        got[1] = True
        self.cache.measure(index)

    def many(self, dump, pids, strengths) -> dict:
        """{pid: Criterion} of the particles ``pids`` (each with contacts) that are not
        screened out: for the BEM criteria, shape by shape, the evaluator built (or
        fetched) once, the bound checked per particle, the rest in one
        :meth:`~pybsem.breakage.criteria.BemEvaluator.many` call (the first call of a new
        evaluator counted as building it, all its particles but one as reusing it)."""
        if not self.bem:
            return {pid: self(dump, pid, strengths[pid]) for pid in pids}
        by_shape = {}
        for pid in pids:
            by_shape.setdefault(int(dump.particle(pid)["shape"]), []).append(pid)
        out = {}
        for index, group in by_shape.items():
            got = self._evaluator(index, dump.shapes[index - 1])
            ev = got[0]
            todo, loads = [], []
            for pid in group:
                c = dump.local_frame(pid)
                if ev.bound(c.forces, c.points) < strengths[pid]:
                    self.cost.screened += 1
                    continue
                todo.append(pid)
                loads.append((c.forces, c.points, list(c.role), c.vertex, c.edge))
            if not todo:
                continue
            t0 = time.perf_counter()
            found = ev.many(loads)
            self._count_solves(got, index, len(todo), time.perf_counter() - t0)
            out.update(zip(todo, found))
        return out


def evaluate_cycle(crit: Criteria, dump, strengths, min_diameter, comm=None):
    """{pid: Criterion} of every candidate (contacts, area-equivalent diameter >=
    ``min_diameter``) whose criterion was computed, the same dict on every rank, and the
    cycle's :class:`CycleCost` (summed over the ranks)."""
    size = comm.Get_size() if comm is not None else 1
    rank = comm.Get_rank() if comm is not None else 0
    crit.cost = CycleCost()
    evicted0, crit.cache.peak = crit.cache.evicted, crit.cache.bytes
    t0 = time.perf_counter()
    mine, todo = {}, []
    for pid in dump.ids.tolist():
        if math.sqrt(4.0 * dump.shape_of(pid).area / math.pi) < min_diameter:
            continue
        if dump.particle(pid)["ncontacts"] == 0:
            continue
        crit.cost.candidates += 1
        if pid % size != rank:
            continue
        if crit.batch:
            todo.append(pid)
            continue
        c = crit(dump, pid, strengths[pid])
        if c is not None:
            mine[pid] = c
    if todo:
        found = crit.many(dump, todo, strengths)
        mine = {pid: found[pid] for pid in sorted(found) if found[pid] is not None}
    crit.cost.wall = time.perf_counter() - t0
    crit.cost.evicted = crit.cache.evicted - evicted0
    crit.cost.cache_bytes = crit.cache.peak
    if comm is None:
        return mine, crit.cost
    parts = comm.allgather((mine, crit.cost))
    out, cost = {}, CycleCost()
    for got, c in parts:
        out.update(got)
        cost.add(c)
    cost.candidates = crit.cost.candidates    # every rank counts all candidates
    return out, cost
