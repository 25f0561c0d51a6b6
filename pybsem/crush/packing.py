"""Crushing of a packing (docs/breakage.md 6c): load levels, quasi-static cycles, breakage.

``inputs/crushing.in`` (or any input keeping its contract) defines the scene. For each bar
force level: the bar force is set, and cycles repeat: run the DEM to the quasi-static
criteria, write the contact dump, evaluate the criterion of every particle not below the
comminution limit (divided among the ranks, :mod:`.evaluate`), split those whose value
reaches their strength (all in one cycle, :mod:`.fragments`), continue the friction
history of their surviving contacts on the fragments (:mod:`.history`), until a cycle
breaks nothing (or ``max_cycles``). Fragments draw new strengths for their own area.
Every rank reads the same contact dump and the gathered verdicts, so every rank issues
the same LAMMPS commands. After chosen cycles a LAMMPS restart and the driver's state are
written (:mod:`.checkpoint`); ``resume`` continues from them.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..breakage.criteria import check_criterion
from ..breakage.splitter import MAX_MIN_FRACTION, split_min_fraction
from ..frames import rotation
from .checkpoint import save_state
from .evaluate import Criteria, evaluate_cycle
from .evaluators import DEFAULT_CACHE_BYTES, check_cache_bytes
from .fragments import ParentState, ShapeRegistry, replace_by_fragments
from .history import Crack, continue_history, forget_parents, parent_contacts
from .scaling import MARGIN, DensityScaling
from .scene import Scene, SceneError, walls

PROGRESS_SECONDS = 60.0     # the least time between two progress lines of a quasi-static run

__all__ = ["PackingSetup", "PackingLog", "run_packing", "SceneError", "level_state"]


@dataclass(frozen=True)
class PackingSetup:
    input: str
    criterion: str = "bem"
    levels: tuple | None = None       # bar forces (N); None: the input's `levels`
    min_diameter: float = 0.0         # m: particles below it never break
    max_cycles: int = 20              # breakage cycles per level
    max_steps: int = 2000000          # per quasi-static run
    grid: int = 31                    # BEM points per bounding diameter
    variables: tuple = ()             # (name, value) pairs for -var
    restart_every: int = 0            # cycles (in all) between restarts; 0: none
    stop_after: int = 0               # stop after this many cycles in all (a restart
                                      # is written); 0: run the whole programme
    stress_cycles: tuple = ()         # cycles (in all) whose stress file is written
    stress_every: int = 0             # ... and every k-th cycle
    min_fragment: float = 0.0         # smallest fragment, a fraction of the fragments'
                                      # area (the crack moved inward; splitter)
    bem_cache_bytes: float = DEFAULT_CACHE_BYTES   # per rank: the bem criteria's evaluators
    density_scaling: bool = False     # small fragments heavier, the time step kept (scaling.py)

    def __post_init__(self):
        check_criterion(self.criterion)
        if not self.min_diameter >= 0:
            raise ValueError(f"min_diameter must be >= 0, got {self.min_diameter!r}")
        check_cache_bytes(self.bem_cache_bytes)
        if not 0.0 <= self.min_fragment <= MAX_MIN_FRACTION:
            raise ValueError(f"min_fragment must be in [0, {MAX_MIN_FRACTION}], got "
                             f"{self.min_fragment!r}")
        for name in ("restart_every", "stop_after", "stress_every"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")

    def saves_stress(self, total) -> bool:
        return total in self.stress_cycles or (self.stress_every > 0
                                               and total % self.stress_every == 0)


@dataclass
class PackingLog:
    events: list = field(default_factory=list)     # one dict per broken particle
    levels: list = field(default_factory=list)     # one dict per level
    gradings: list = field(default_factory=list)   # (level, diameters, passing)
    cycles: list = field(default_factory=list)     # one dict per cycle (the work done)
    initial_mass: float = 0.0
    final_mass: float = 0.0
    shapes_added: int = 0
    shapes_reused: int = 0
    not_split: int = 0         # failing particles whose crack left a side without a core
    parent_contacts: int = 0   # contacts of the parents when they split
    history_continued: int = 0  # of them continued on a fragment (breakage.md 4)
    fragment_contacts: int = 0  # contacts of the fragments found after the splits
    complete: bool = True      # False: stopped after stop_after cycles (resume it)
    density_scaled: int = 0    # fragments created with a density scaling factor > 1
    largest_density_scale: float = 1.0

    def as_dict(self):
        d = dict(self.__dict__)
        d["gradings"] = [[lv, dd.tolist(), pp.tolist()] for lv, dd, pp in self.gradings]
        return d

    @classmethod
    def from_dict(cls, d):
        d = dict(d)
        d["gradings"] = [(lv, np.array(dd), np.array(pp)) for lv, dd, pp in d["gradings"]]
        return cls(**d)


def level_state(dump, density, thickness, where, masses=None):
    """Per-level numbers: bar stress (N/m^2 over the wall width and thickness), void ratio
    e = (W h - A_s)/A_s with A_s = sum m/(rho t) (mass-equivalent solid area), particles;
    also the particles' own area A_p (their shapes: less than A_s once particles split, by
    the corners a split loses, breakage.md 4) and e_p = (W h - A_p)/A_p.
    ``masses``: the particles' true masses (density scaling), default the dump's."""
    xlo, xhi, ylo, ybar = walls(dump, where)
    mass = float(np.sum(dump.particles["mass"] if masses is None else masses))
    solid = mass / (density * thickness)
    area = float(np.sum(dump.areas()))
    box = (xhi - xlo) * (ybar - ylo)
    return {"width": xhi - xlo, "height": ybar - ylo, "solid_area": solid,
            "void_ratio": (box - solid) / solid, "particles": dump.n_particles,
            "mass": mass, "particle_area": area, "void_ratio_particles": (box - area) / area}


def _split(dump, pid, crit, min_fragment=0.0):
    """The split of particle ``pid`` along ``crit``'s crack, or None. A disk's fragments get
    the sphero-radius max(0.05 R, 2 delta_max) (delta_max its deepest contact), so that no
    fragment starts deeper than half its sphero-radius in a neighbour; none above R/2.
    ``min_fragment``: the crack is moved inward until the smaller fragment has that
    fraction of the fragments' area (splitter.split_min_fraction)."""
    shape = dump.shape_of(pid)
    fraction = 0.05
    if shape.is_disk:
        deltas = dump.contacts_of(pid)["delta"]
        if deltas.size:
            fraction = max(fraction, 2.0 * float(deltas.max()) / shape.sphero_radius)
        if fraction > 0.5:
            return None
    return split_min_fraction(shape, crit.point, crit.normal, min_fragment,
                              disk_sphero_fraction=fraction)


def rotational_time_scale(dump, kn, skip=(), extra=()):
    """min over the particles of sqrt(m/kn) * rho_g / r_b (s): rho_g = sqrt(I/m) the radius
    of gyration, r_b the bounding radius. A fragment has a smaller rho_g / r_b than its
    parent (half an octagon: 0.52 against 0.67), so its rotation needs a shorter step.
    ``skip``: ids of the dump left out (split parents); ``extra``: (m, I, r_b) of bodies
    not in the dump (their fragments)."""
    keep = ~np.isin(dump.ids, np.asarray(list(skip), dtype=dump.ids.dtype))
    m = np.asarray(dump.particles["mass"], float)[keep]
    inertia = np.asarray(dump.particles["inertia"], float)[keep]
    rb = np.array([dump.shape_of(i).bounding_radius for i in dump.ids[keep]])
    if extra:
        m, inertia, rb = (np.concatenate([a, np.array(b, float)])
                          for a, b in zip((m, inertia, rb), zip(*extra)))
    return float(np.min(np.sqrt(m / kn) * np.sqrt(inertia / m) / rb))


def _grading(dump, m):
    """(area-equivalent diameters sorted, mass fraction passing) of the particles, ``m``
    their true masses."""
    d = np.sqrt(4.0 * dump.areas() / math.pi)
    order = np.argsort(d, kind="stable")
    return d[order], np.cumsum(m[order]) / m.sum()


class _Run:
    """The state of a crushing run between cycles (all of it is in the checkpoint)."""

    def __init__(self, setup, model, out, say, comm, lines):
        self.setup, self.model, self.out, self.say, self.comm = setup, model, out, say, comm
        self.lines = lines if lines is not None else []
        self.rank = comm.Get_rank() if comm is not None else 0
        self.log = PackingLog()
        self.li, self.cycle, self.total = 0, 1, 0
        self.evaluated = self.screened = 0
        self.t0 = time.perf_counter()

    # ------------------------------------------------------------------ state
    def start(self, scene, seed):
        dump = scene.first_dump
        self.mat = dump.material
        self.registry = ShapeRegistry("shapes", len(dump.shapes))
        self.rng = np.random.default_rng(seed)
        areas = dump.areas()
        self.strengths = dict(zip(dump.ids.tolist(), self.model.sample(areas, self.rng)))
        self.log.initial_mass = float(np.sum(dump.particles["mass"]))
        # the input's time step keeps its ratio to the rotational time scale
        t0 = rotational_time_scale(dump, self.kn)
        self.dt_ratio = scene.lmp.extract_global("dt") / t0
        self.scaling = DensityScaling(MARGIN * t0 if self.setup.density_scaling else None)

    @property
    def kn(self):
        return float(self.mat["kn"])

    def state(self, scene, levels, argv) -> dict:
        return {"argv": list(argv), "cwd": os.getcwd(), "levels": list(levels), "li": self.li, "cycle": self.cycle,
                "total": self.total, "step": scene.step, "n_dump": scene.n_dump,
                "history_slots": scene.history_slots,
                "dt": scene.lmp.extract_global("dt"), "dt_ratio": self.dt_ratio,
                "material": self.mat, "strengths": {str(k): v for k, v in self.strengths.items()},
                "rng": self.rng.bit_generator.state, "registry": self.registry.as_dict(),
                "evaluated": self.evaluated, "screened": self.screened,
                "scaling": self.scaling.as_dict(),
                "log": self.log.as_dict(), "lines": list(self.lines)}

    def restore(self, doc):
        self.li, self.cycle, self.total = doc["li"], doc["cycle"], doc["total"]
        self.dt_ratio, self.mat = doc["dt_ratio"], doc["material"]
        self.strengths = {int(k): v for k, v in doc["strengths"].items()}
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = doc["rng"]
        self.registry = ShapeRegistry.from_dict(doc["registry"])
        self.evaluated, self.screened = doc["evaluated"], doc["screened"]
        # a state saved before density scaling existed has none
        self.scaling = (DensityScaling.from_dict(doc["scaling"]) if "scaling" in doc
                        else DensityScaling())
        self.log = PackingLog.from_dict(doc["log"])
        self.lines[:] = doc["lines"]

    # ------------------------------------------------------------------ a cycle
    def progress(self, levels):
        """Scene.settle's progress: a line at most every PROGRESS_SECONDS."""
        last = [time.perf_counter()]

        def told(steps, failing, n):
            now = time.perf_counter()
            if now - last[0] >= PROGRESS_SECONDS:
                last[0] = now
                self.say(f"level {self.li + 1}/{len(levels)}, cycle {self.cycle}: not yet "
                         f"quasi-static after {steps} steps, {failing} bodies (of {n} particles "
                         f"and the bar) failing the criteria, {now - self.t0:.1f} s")
        return told

    def cycle_once(self, scene, crit, force, levels):
        s = self.setup
        t = time.perf_counter()
        scene.settle(force, 100, s.max_steps, progress=self.progress(levels))
        t_dem = time.perf_counter() - t
        dump = scene.dump()
        self.total += 1
        n_eval = scene.n_dump
        # the dump's true masses, with the factors of its particles (split_all changes them)
        masses = self.scaling.true_masses(dump)
        broken, cost = 0, None
        if self.cycle <= s.max_cycles:
            found, cost = evaluate_cycle(crit, dump, self.strengths, s.min_diameter, self.comm)
            self.evaluated += cost.evaluated
            self.screened += cost.screened
            if s.saves_stress(self.total):
                self.save_stress(scene, n_eval, sorted(found))
            broken = self.split_all(scene, dump, found, force, n_eval)
        row = {"cycle_in_all": self.total, "level": self.li + 1, "cycle": self.cycle,
               "dump": n_eval, "particles": dump.n_particles, "broken": broken,
               "dem_seconds": t_dem}
        row.update(cost.as_dict() if cost is not None else {})
        self.log.cycles.append(row)
        bem = (f"; BEM solvers {cost.solvers_built} new ({cost.build_seconds:.2f} s), "
               f"{cost.solves_reused} reused ({cost.solve_seconds:.2f} s), "
               f"{cost.screened} screened, {cost.evicted} evicted (cache "
               f"{cost.cache_bytes / 2 ** 20:.0f} MiB at most)"
               if cost is not None and crit.bem else "")
        self.say(f"level {self.li + 1}/{len(levels)} (bar {force:.6g} N), cycle {self.cycle} "
                 f"({self.total} in all): {broken} broken, {len(self.log.events)} so far, "
                 f"{dump.n_particles} particles{bem}, {time.perf_counter() - self.t0:.1f} s")
        if broken == 0:
            st = level_state(dump, float(self.mat["density"]), float(self.mat["thickness"]),
                             s.input, masses)
            st.update(level=self.li + 1, bar_force=force,
                      bar_stress=force / (st["width"] * float(self.mat["thickness"])),
                      cycles=self.cycle, broken=len(self.log.events),
                      screened_so_far=self.screened, evaluated_so_far=self.evaluated)
            self.log.levels.append(st)
            self.log.gradings.append((self.li + 1,) + _grading(dump, masses))
            self.li, self.cycle = self.li + 1, 1
        else:
            self.cycle += 1
        self.log.final_mass = float(np.sum(masses))

    def split_all(self, scene, dump, found, force, n_eval):
        """Split every particle whose value reaches its strength; returns how many broke."""
        events = [(pid, c) for pid, c in sorted(found.items()) if c.value >= self.strengths[pid]]
        if not events:
            return 0
        hist = scene.history()
        new_id = int(dump.ids.max()) + 1
        thickness = float(self.mat["thickness"])
        cracks, bodies = [], []
        for pid, c in events:
            split = _split(dump, pid, c, self.setup.min_fragment)
            if split is None:
                self.log.not_split += 1
                continue
            parent = ParentState.from_dump(dump, pid).unscaled(self.scaling.factor(pid))
            # the parent's own density (a fragment's is above the fix's), so m- + m+ = m
            density = parent.mass / (split.parent_area * thickness)
            masses, inertias = split.masses(parent.mass), split.inertias(parent.mass)
            frags = (split.minus, split.plus)
            scales = tuple(self.scaling.new_factor(i, f.shape.bounding_radius, self.kn)
                           for i, f in zip(inertias, frags))
            frag = replace_by_fragments(scene.lmp, split, parent, density, self.registry, new_id,
                                        scales=scales)
            self.scaling.set(pid, scales[0])
            self.scaling.set(new_id, scales[1])
            self.log.density_scaled += sum(f > 1.0 for f in scales)
            self.log.largest_density_scale = max(self.log.largest_density_scale, *scales)
            strength = self.strengths[pid]
            self.strengths[pid], self.strengths[new_id] = self.model.sample(
                np.array([split.minus.area, split.plus.area]), self.rng)
            R = rotation(parent.theta)
            p, e = parent.x + R @ split.point, R @ split.normal
            cracks.append(Crack(pid, new_id, p, e))
            bodies += [(s * m, s * i, f.shape.bounding_radius)
                       for m, i, f, s in zip(masses, inertias, frags, scales)]
            self.log.events.append({
                "level": self.li + 1, "bar_force": force, "cycle": self.cycle, "dump": n_eval,
                "particle": pid, "criterion_value": c.value, "strength": strength,
                "crack_x": p[0], "crack_y": p[1], "normal_x": e[0], "normal_y": e[1],
                "fragments": f"{pid} {new_id}", "area_parent": split.parent_area,
                "area_minus": split.minus.area, "area_plus": split.plus.area,
                "density_factor": split.density_factor,
                "shapes": f"{frag.shape_index[0]} {frag.shape_index[1]}"})
            new_id += 1
        if not cracks:
            return 0
        # the fragments' rotation: shorten the step (never lengthen it) before any run
        dt = self.dt_ratio * rotational_time_scale(dump, self.kn, [c.parent for c in cracks],
                                                   bodies)
        # (a relative 1e-12 below: the rounding of dt_ratio * T0, a scaled fragment's T)
        if dt < scene.lmp.extract_global("dt") * (1.0 - 1e-12):
            scene.lmp.command(f"timestep {dt!r}")
        self.transfer_history(scene, dump, hist, cracks)
        return len(cracks)

    def transfer_history(self, scene, dump, hist, cracks):
        """Friction history of the parents' contacts continued on the fragments (history.py),
        and the dump of the state the next cycle starts from."""
        parents = [c.parent for c in cracks]
        old = parent_contacts(dump, hist, parents)
        scene.set_history(forget_parents(scene.history(), parents,
                                         parents + [c.plus for c in cracks]))
        after = scene.dump()                 # run 0: the fragments' contacts, keyed
        h, continued, found = continue_history(
            after, scene.history(), cracks, old, lambda f: after.shape_of(f).sphero_radius)
        scene.set_history(h)
        scene.dump(again=True)               # its records with the continued history
        self.log.parent_contacts += len(old)
        self.log.history_continued += continued
        self.log.fragment_contacts += found

    def save_stress(self, scene, n_eval, ids):
        """The stress file of this cycle's evaluated particles (pybsem.stress, every rank;
        the criterion's load model, the stress command's defaults otherwise)."""
        from ..breakage.criteria import BEM_CRITERIA
        from ..stress import run as stress_run

        if not ids:
            return
        # a bem criterion's load model; the paper's rule for the others
        model = BEM_CRITERIA.get(self.setup.criterion, "paper")
        path = self.out / "stress" / f"cycle_{self.total:04d}.h5"
        if self.rank == 0:
            path.parent.mkdir(exist_ok=True)
        scene.barrier()
        code = stress_run([str(scene.dump_path(n_eval)), "-o", str(path), "--particles",
                           ",".join(map(str, ids)), "--load-model", model,
                           "--grid", str(self.setup.grid), "--trusted-only",
                           "--quantity", "max_principal", "-q"])
        if code != 0:
            raise RuntimeError(f"the stress file {path} of cycle {self.total} failed "
                               f"(pybsem.stress exit {code})")

    def checkpoint(self, scene, levels, argv):
        path = self.out / "restart" / f"cycle_{self.total:04d}.restart"
        scene.write_restart(path)
        save_state(self.out, self.state(scene, levels, argv), path, self.rank)
        scene.barrier()


def _levels(setup, scene):
    levels = setup.levels
    if levels is None:
        text = scene.lmp.extract_variable("levels")
        if text is None:
            raise SceneError(f"{setup.input}: no variable levels and no --levels given")
        levels = tuple(float(x) for x in str(text).split())
    if not levels or any(not (f > 0) for f in levels):
        raise SceneError(f"bar force levels must be > 0 N, got {levels}")
    return tuple(levels)


def run_packing(setup: PackingSetup, model, seed: int, out, say=print, comm=None,
                resume: dict | None = None, argv=(), lines=None, on_level=None) -> PackingLog:
    """Run the crushing programme; ``model`` a Weibull or Deterministic strength; returns
    the :class:`PackingLog` (events, levels, gradings, per-cycle work). ``say`` gets the
    progress lines (``lines``: the list they are collected in, saved with the state);
    ``comm`` an mpi4py communicator for a run on several ranks (every rank calls this).
    ``resume``: a state of :func:`pybsem.crush.checkpoint.load_state` to continue from;
    ``argv``: the command line, saved with the state; ``on_level(log)``: called on rank 0
    after every level (the outputs so far, e.g. for a run stopped by a time limit)."""
    out = Path(out)
    run = _Run(setup, model, out, say, comm, lines)
    if resume is None:
        scene = Scene(setup, out, comm)
    else:
        scene = Scene.resumed(setup, out, resume, comm)
    try:
        if resume is None:
            levels = _levels(setup, scene)
            run.start(scene, seed)
        else:
            levels = tuple(resume["levels"])
            run.restore(resume)
            scene.lmp.command(f"timestep {resume['dt']!r}")
            say(f"resumed at level {run.li + 1}, cycle {run.cycle} ({run.total} cycles done)")
        crit = Criteria(setup.criterion, setup.grid, float(run.mat["thickness"]),
                        setup.bem_cache_bytes)
        while run.li < len(levels):
            level = run.li
            run.cycle_once(scene, crit, levels[run.li], levels)
            if run.li != level and on_level is not None and run.rank == 0:
                run.log.complete = run.li == len(levels)
                on_level(run.log)
            if run.li == len(levels):
                break
            stop = setup.stop_after and run.total >= setup.stop_after
            if stop:
                say(f"stopped after {run.total} cycles; continue with --resume {out}")
            if stop or (setup.restart_every and run.total % setup.restart_every == 0):
                run.checkpoint(scene, levels, argv)
            if stop:
                run.log.complete = False
                break
        run.log.shapes_added = run.registry.count - run.registry.initial
        run.log.shapes_reused = run.registry.reused
    finally:
        scene.close()
    return run.log
