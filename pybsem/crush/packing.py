"""Crushing of a packing (docs/breakage.md): load levels, quasi-static cycles, breakage.

``inputs/crushing.in`` (or any input keeping its contract) defines the scene. For each bar
force level: the bar force is set, and cycles repeat: run the DEM to the quasi-static
criteria, write the contact dump, evaluate the criterion of every particle not below the
comminution limit, split those whose value reaches their strength (all in one cycle,
``pybsem.crush.fragments``), until a cycle breaks nothing (or ``max_cycles``). Fragments
draw new strengths for their own area. Under ``mpiexec`` LAMMPS runs on every rank
(``comm``); every rank reads the same contact dump (after a barrier) and so decides the
same breakage and issues the same commands.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..breakage.criteria import (BEM_LOAD_MODEL, characteristic_stress, check_criterion,
                                 outward_normals, tensile_bound)
from ..breakage.splitter import split_shape
from ..dump import read_dump
from ..frames import rotation
from ..lammps_plugin import open_lammps
from .fragments import ParentState, ShapeRegistry, replace_by_fragments

__all__ = ["PackingSetup", "run_packing", "SceneError"]

HISTORY_VALUES = 24 * 5
REQUIRED_FIXES = ("shapes", "bar", "qs")


class SceneError(ValueError):
    """The input does not keep the driver's contract (names the input and what is missing)."""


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

    def __post_init__(self):
        check_criterion(self.criterion)
        if not self.min_diameter >= 0:
            raise ValueError(f"min_diameter must be >= 0, got {self.min_diameter!r}")


@dataclass
class PackingLog:
    events: list = field(default_factory=list)     # one dict per broken particle
    levels: list = field(default_factory=list)     # one dict per level
    gradings: list = field(default_factory=list)   # (level, diameters, passing)
    initial_mass: float = 0.0
    final_mass: float = 0.0
    shapes_added: int = 0
    shapes_reused: int = 0
    not_split: int = 0         # failing particles whose crack left a side without a core


class _Scene:
    def __init__(self, setup: PackingSetup, out: Path, comm=None):
        args = ["-log", str(out / "lammps.log"), "-screen", "none", "-nocite"]
        for k, v in setup.variables:
            args += ["-var", str(k), str(v)]
        self.comm = comm
        self.lmp = open_lammps(args, comm=comm)
        self.out = out
        try:
            self.lmp.file(setup.input)
        except Exception as exc:
            raise SceneError(f"{setup.input}: LAMMPS stopped: {exc}") from None
        fixes = self.lmp.available_ids("fix")
        missing = [f for f in REQUIRED_FIXES if f not in fixes]
        if missing:
            raise SceneError(f"{setup.input}: no fix with ID {', '.join(missing)} "
                             "(the driver needs fix IDs shapes, bar and qs)")
        for name in ("Mbar", "Cbar"):
            if self.lmp.extract_variable(name) is None:
                raise SceneError(f"{setup.input}: no variable {name} (the bar's mass and damping)")
        self.bar_mass = float(self.lmp.extract_variable("Mbar"))
        self.bar_damping = float(self.lmp.extract_variable("Cbar"))
        for k, name in ((1, "yb"), (2, "vb")):
            self.lmp.command(f"variable {name} equal f_bar[{k}]")
        self.lmp.command("variable qs equal f_qs")
        self.n_dump = 0
        # the walls, before anything moves (a scene without walls loses its particles)
        _walls(self.dump(), setup.input)

    def settle(self, force, qs_every, max_steps):
        c, v = self.lmp.command, self.lmp.extract_variable
        y, vel = float(v("yb")), float(v("vb"))
        c("unfix bar")
        c(f"fix bar all bsem/bar y {y!r} force {-float(force)!r} mass {self.bar_mass!r} "
          f"damping {self.bar_damping!r} velocity {vel!r}")
        if "stop" in self.lmp.available_ids("fix"):
            c("unfix stop")
        c(f"fix stop all halt {qs_every} v_qs == 1 error continue")
        c(f"run {max_steps}")
        if v("qs") != 1.0:
            raise RuntimeError(f"no quasi-static state within {max_steps} steps at bar force "
                               f"{force:.6g} N")

    def dump(self):
        self.n_dump += 1
        path = self.out / "dumps" / f"cycle_{self.n_dump:04d}.dump"
        path.parent.mkdir(exist_ok=True)
        # the records of a fresh force evaluation (a run ended by fix halt may not keep
        # its last step's records); run 0 does not advance the tangential history
        self.lmp.command("run 0")
        self.lmp.command(f"write_contact_dump {path}")
        if self.comm is not None:
            self.comm.Barrier()          # the file is complete before any rank reads it
        return read_dump(path)


def _walls(dump, where):
    w = dump.walls
    need = {-1: "xlo", -2: "xhi", -3: "ylo", -5: "bar"}
    missing = [n for k, n in need.items() if k not in w]
    if missing:
        raise SceneError(f"{where}: the scene has no {', '.join(missing)} wall (the driver "
                         "needs walls xlo, xhi, ylo and the bar)")
    return w[-1][1], w[-2][1], w[-3][1], w[-5][1]


def level_state(dump, density, thickness, where):
    """Per-level numbers: bar stress (N/m^2 over the wall width and thickness), void ratio
    e = (W h - A_s)/A_s with A_s = sum m/(rho t) (mass-equivalent solid area), particles."""
    xlo, xhi, ylo, ybar = _walls(dump, where)
    solid = float(np.sum(dump.particles["mass"])) / (density * thickness)
    box = (xhi - xlo) * (ybar - ylo)
    return {"width": xhi - xlo, "height": ybar - ylo, "solid_area": solid,
            "void_ratio": (box - solid) / solid, "particles": dump.n_particles,
            "mass": float(np.sum(dump.particles["mass"]))}


class _Criteria:
    """The criterion of each particle of a dump; BEM solvers cached by shape index."""

    def __init__(self, setup, thickness):
        self.s, self.t = setup, thickness
        self.solvers = {}
        self.screened = 0
        self.evaluated = 0

    def _solver(self, index, shape):
        got = self.solvers.get(index)
        if got is None:
            from .. import Disk, Spheropolygon, StressSolver

            body = (Disk(shape.sphero_radius) if shape.is_disk
                    else Spheropolygon(shape.vertices, shape.sphero_radius))
            sol = StressSolver(body, thickness=self.t, warn_imbalance=None,
                               load_model=BEM_LOAD_MODEL)
            g = np.linspace(-shape.bounding_radius, shape.bounding_radius, self.s.grid)
            pts = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
            got = self.solvers[index] = (sol, pts[sol.trusted(pts)])
        return got

    def __call__(self, dump, pid, strength):
        c = dump.local_frame(pid)
        shape = c.shape
        if len(c) == 0:
            return None
        if self.s.criterion != "bem":
            self.evaluated += 1
            return characteristic_stress(self.s.criterion, c.forces, c.points, shape.area, self.t)
        index = int(dump.particle(pid)["shape"])
        sol, pts = self._solver(index, shape)
        delta = 0.5 * sol.element_length if shape.is_disk else shape.sphero_radius
        bound = tensile_bound(c.forces, c.points, outward_normals(shape.vertices, c.points),
                              shape.area, self.t, delta=delta, disk=shape.is_disk)
        if bound < strength:
            self.screened += 1
            return None
        self.evaluated += 1
        sig = sol.stress(pts, forces=c.forces, at=c.points, roles=list(c.role),
                         vertices=c.vertex, edges=c.edge)
        return characteristic_stress("bem", c.forces, c.points, shape.area, self.t,
                                     sigma=sig, points=pts)


def _split(dump, pid, crit):
    """The split of particle ``pid`` along ``crit``'s crack, or None. A disk's fragments get
    the sphero-radius max(0.05 R, 2 delta_max) (delta_max its deepest contact), so that no
    fragment starts deeper than half its sphero-radius in a neighbour; none above R/2."""
    shape = dump.shape_of(pid)
    fraction = 0.05
    if shape.is_disk:
        deltas = dump.contacts_of(pid)["delta"]
        if deltas.size:
            fraction = max(fraction, 2.0 * float(deltas.max()) / shape.sphero_radius)
        if fraction > 0.5:
            return None
    return split_shape(shape, crit.point, crit.normal, disk_sphero_fraction=fraction)


def rotational_time_scale(dump, kn):
    """min over the particles of sqrt(m/kn) * rho_g / r_b (s): rho_g = sqrt(I/m) the radius
    of gyration, r_b the bounding radius. A fragment has a smaller rho_g / r_b than its
    parent (half an octagon: 0.52 against 0.67), so its rotation needs a shorter step."""
    m = np.asarray(dump.particles["mass"], float)
    inertia = np.asarray(dump.particles["inertia"], float)
    rb = np.array([dump.shape_of(i).bounding_radius for i in dump.ids])
    return float(np.min(np.sqrt(m / kn) * np.sqrt(inertia / m) / rb))


def _grading(dump):
    """(area-equivalent diameters sorted, mass fraction passing) of the particles."""
    d = np.array([math.sqrt(4.0 * dump.shape_of(i).area / math.pi) for i in dump.ids])
    m = np.asarray(dump.particles["mass"], float)
    order = np.argsort(d, kind="stable")
    return d[order], np.cumsum(m[order]) / m.sum()


def run_packing(setup: PackingSetup, model, seed: int, out, say=print, comm=None) -> PackingLog:
    """Run the crushing programme; ``model`` a Weibull or Deterministic strength; returns
    the :class:`PackingLog` (events, levels, gradings). ``say`` gets the progress lines;
    ``comm`` an mpi4py communicator for a run on several ranks (every rank calls this)."""
    out = Path(out)
    scene = _Scene(setup, out, comm)
    rng = np.random.default_rng(seed)
    log = PackingLog()
    t0 = time.perf_counter()
    try:
        levels = setup.levels
        if levels is None:
            text = scene.lmp.extract_variable("levels")
            if text is None:
                raise SceneError(f"{setup.input}: no variable levels and no --levels given")
            levels = tuple(float(x) for x in str(text).split())
        if not levels or any(not (f > 0) for f in levels):
            raise SceneError(f"bar force levels must be > 0 N, got {levels}")
        strengths, registry, crit, mat = None, None, None, None
        for li, force in enumerate(levels, start=1):
            for cycle in range(1, setup.max_cycles + 2):
                scene.settle(force, 100, setup.max_steps)
                dump = scene.dump()
                if strengths is None:
                    _walls(dump, setup.input)
                    mat = dump.material
                    crit = _Criteria(setup, float(mat["thickness"]))
                    registry = ShapeRegistry("shapes", len(dump.shapes))
                    areas = np.array([dump.shape_of(i).area for i in dump.ids])
                    strengths = dict(zip(dump.ids.tolist(), model.sample(areas, rng)))
                    log.initial_mass = float(np.sum(dump.particles["mass"]))
                    # the input's time step keeps its ratio to the rotational time scale
                    dt_ratio = scene.lmp.extract_global("dt") / rotational_time_scale(
                        dump, float(mat["kn"]))
                broken = _cycle(scene, dump, setup, crit, strengths, registry, model, rng,
                                mat, li, force, cycle, log) if cycle <= setup.max_cycles else 0
                if broken:
                    # the fragments' rotation: shorten the step (never lengthen it)
                    after = scene.dump()
                    dt = dt_ratio * rotational_time_scale(after, float(mat["kn"]))
                    if dt < scene.lmp.extract_global("dt"):
                        scene.lmp.command(f"timestep {dt!r}")
                say(f"level {li}/{len(levels)} (bar {force:.6g} N), cycle {cycle}: "
                    f"{broken} broken, {len(log.events)} so far, {dump.n_particles} "
                    f"particles, {time.perf_counter() - t0:.1f} s")
                if broken == 0:
                    break
            st = level_state(dump, float(mat["density"]), float(mat["thickness"]), setup.input)
            st.update(level=li, bar_force=force, bar_stress=force / (st["width"] * float(mat["thickness"])),
                      cycles=cycle, broken=len(log.events), screened_so_far=crit.screened,
                      evaluated_so_far=crit.evaluated)
            log.levels.append(st)
            log.gradings.append((li,) + _grading(dump))
        log.final_mass = st["mass"]
        log.shapes_added = registry.count - registry.initial
        log.shapes_reused = registry.reused
    finally:
        scene.lmp.close()
    return log


def _cycle(scene, dump, setup, crit, strengths, registry, model, rng, mat, li, force, cycle, log):
    """Evaluate every particle, split the failing ones; returns how many broke."""
    events = []
    for pid in dump.ids.tolist():
        shape = dump.shape_of(pid)
        if math.sqrt(4.0 * shape.area / math.pi) < setup.min_diameter:
            continue
        c = crit(dump, pid, strengths[pid])
        if c is not None and c.value >= strengths[pid]:
            events.append((pid, c))
    new_id = int(dump.ids.max()) + 1
    thickness = float(mat["thickness"])
    n = 0
    for pid, c in events:
        split = _split(dump, pid, c)
        if split is None:
            log.not_split += 1
            continue
        parent = ParentState.from_dump(dump, pid)
        # the parent's own density (a fragment's is above the fix's), so m- + m+ = m
        density = parent.mass / (split.parent_area * thickness)
        frag = replace_by_fragments(scene.lmp, split, parent, density, registry, new_id,
                                    HISTORY_VALUES)
        strength = strengths[pid]
        strengths[pid], strengths[new_id] = model.sample(
            np.array([split.minus.area, split.plus.area]), rng)
        R = rotation(parent.theta)
        p, e = parent.x + R @ split.point, R @ split.normal
        log.events.append({
            "level": li, "bar_force": force, "cycle": cycle, "particle": pid,
            "criterion_value": c.value, "strength": strength,
            "crack_x": p[0], "crack_y": p[1], "normal_x": e[0], "normal_y": e[1],
            "fragments": f"{pid} {new_id}", "area_parent": split.parent_area,
            "area_minus": split.minus.area, "area_plus": split.plus.area,
            "density_factor": split.density_factor, "shapes": f"{frag.shape_index[0]} {frag.shape_index[1]}"})
        new_id += 1
        n += 1
    return n
