"""Reading the runs of the breakage validation into numbers (docs/breakage-validation.md).

A packing run of ``python -m pybsem.crush`` writes ``levels.csv``, ``grading.csv``,
``breakage.csv`` and ``summary.json`` (after every level with the current driver:
``complete: false`` until the end); a run of an older driver stopped before its end has
only its ``lammps.log`` and the contact dumps of every cycle (``dumps/``). :func:`packing`
reads either: from the dumps it rebuilds the levels that were finished (a level is
finished when a later level's bar force was set), each from the last dump of its level,
the splits counted by the driver's ``create_atoms`` lines before that dump.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..dump import read_dump
from .breakage_analysis import fractal_dimension, survival_statistics, yield_stress

__all__ = ["PackingRun", "packing", "single", "weibull", "grading_points", "dem_cost",
           "FIT_POINTS"]

FIT_POINTS = 12        # log-spaced sizes of the fractal fit


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _json(path):
    return json.loads(Path(path).read_text())


@dataclass
class PackingRun:
    """One packing run: per level (bar stress, void ratio, particles, mass, broken so far),
    the final grading (area-equivalent diameters and masses), the events, the run record."""

    name: str
    stress: np.ndarray
    void_ratio: np.ndarray
    particles: np.ndarray
    mass: np.ndarray
    broken: np.ndarray
    gradings: list                 # (level, diameters, masses) per level
    initial_particles: int
    initial_mass: float
    complete: bool                 # the programme ran to its end
    record: dict = field(default_factory=dict)
    events: int = 0
    shapes_added: int = 0
    not_split: int = 0
    time_steps: tuple = ()         # (first, last) time step of the run (s)
    cost: tuple = ()               # dem_cost: (steps, seconds, us per particle-step)
    particle_area: np.ndarray = None   # per level: the particles' own area (m^2)
    box_area: np.ndarray = None        # per level: W h (m^2)
    density_thickness: float = 1.0     # rho t of the material (kg/m^2)

    @property
    def void_ratio_particles(self) -> np.ndarray:
        """Per level: e_p = W h / A_p - 1, the void ratio of the particles' own area."""
        return self.box_area / self.particle_area - 1.0

    @property
    def area_lost(self) -> np.ndarray:
        """Per level: 1 - A_p / A_s, the share of the grains' area (A_s = m0/(rho t)) the
        splits lost."""
        return 1.0 - self.particle_area / self.initial_area

    @property
    def initial_area(self) -> float:
        return self.initial_mass / self.density_thickness

    @property
    def mass_change(self) -> float:
        """Largest |m - m0|/m0 over the levels."""
        return float(np.max(np.abs(self.mass - self.initial_mass)) / self.initial_mass)

    @property
    def lost(self) -> int:
        """Particles missing at the last level: initial + one per split so far - present."""
        return int(self.initial_particles + self.broken[-1] - self.particles[-1])

    def first(self, n: int) -> "PackingRun":
        """The run as it stood after its first ``n`` levels (to compare it with a run of a
        shorter programme); its times (CPU, time steps, DEM cost) are not known per level
        and are left out."""
        n = min(n, len(self.stress))
        if n == len(self.stress):
            return self
        return replace(self, stress=self.stress[:n], void_ratio=self.void_ratio[:n],
                       particles=self.particles[:n], mass=self.mass[:n],
                       broken=self.broken[:n], gradings=[g for g in self.gradings if g[0] <= n],
                       particle_area=_head(self.particle_area, n),
                       box_area=_head(self.box_area, n),
                       complete=True,       # its first n levels are all there
                       events=int(self.broken[n - 1]), time_steps=(), cost=(),
                       record={k: v for k, v in self.record.items() if k != "cpu_s_per_rank"})

    def yield_fit(self):
        return yield_stress(self.stress, self.void_ratio)

    def fractal(self, d_lo, d_hi, level=-1):
        """(D_f by number, r2, D_f by mass, r2) of a level's grading over [d_lo, d_hi]."""
        _, d, m = self.gradings[level]
        at = np.geomspace(d_lo, d_hi, FIT_POINTS)
        dn, rn = fractal_dimension(d, at, method="number")
        dm, rm = fractal_dimension(d, at, weights=m, method="mass")
        return dn, rn, dm, rm


def _head(a, n):
    return None if a is None else a[:n]


def _areas(run_dir, first, levels, rows=()):
    """particle_area, box_area and density_thickness of :class:`PackingRun`: from the rows
    of levels.csv when they have ``particle_area`` (the driver's), else from the last dump
    of each level (:func:`particle_areas`; the first two left out, None, when the log does
    not show every level yet)."""
    rt = float(first.material["density"]) * float(first.material["thickness"])
    if rows and all(r.get("particle_area") for r in rows):
        return {"particle_area": np.array([float(r["particle_area"]) for r in rows]),
                "box_area": np.array([float(r["width"]) * float(r["height"]) for r in rows]),
                "density_thickness": rt}
    a = particle_areas(run_dir, levels)
    if len(a) != levels:
        return {"density_thickness": rt}
    return {"particle_area": a[:, 0], "box_area": a[:, 1], "density_thickness": rt}


def _diameters(dump):
    return np.sqrt(4.0 * dump.areas() / math.pi)


def _state(dump):
    """(void ratio, particles, mass, bar stress / force) of a dump: e = (W h - A_s)/A_s,
    A_s = sum m / (rho t), the definition of pybsem.crush's levels.csv."""
    w = dump.walls
    width, height = w[-2][1] - w[-1][1], w[-5][1] - w[-3][1]
    mat = dump.material
    mass = float(np.sum(dump.particles["mass"]))
    solid = mass / (float(mat["density"]) * float(mat["thickness"]))
    return (width * height - solid) / solid, dump.n_particles, mass, width * float(mat["thickness"])


_FORCE = re.compile(r"^fix bar all bsem/bar .* force (\S+)")
_DUMP = re.compile(r"^write_contact_dump (\S+)")


def _level_dumps(run_dir: Path):
    """[(bar force, [(dump path, splits so far), ...]), ...] per level, from lammps.log (the
    bar force set before each settle, the dumps written, the driver's one create_atoms
    per split)."""
    force, per_level, created = None, [], 0
    for line in (run_dir / "lammps.log").read_text().splitlines():
        if (m := _FORCE.match(line)) and float(m.group(1)) != 0.0:
            f = -float(m.group(1))
            if force != f:
                per_level.append((f, []))
            force = f
        elif (m := _DUMP.match(line)) and per_level:
            per_level[-1][1].append((m.group(1), created))
        elif line.startswith("create_atoms 1 single"):    # the driver's, one per split
            created += 1
    return per_level


def particle_areas(run_dir, levels: int):
    """(particles' own area, box area W h) of each of the first ``levels`` levels, from the
    last dump of each (the area a split loses at its crack's ends is not in it)."""
    out = []
    for _, paths in _level_dumps(Path(run_dir))[:levels]:
        d = read_dump(paths[-1][0])
        w = d.walls
        out.append((float(np.sum(d.areas())),
                    (w[-2][1] - w[-1][1]) * (w[-5][1] - w[-3][1])))
    return np.array(out).reshape(-1, 2)


def _from_dumps(run_dir: Path):
    """Levels rebuilt from lammps.log and the dumps (:func:`_level_dumps`)."""
    per_level = _level_dumps(run_dir)
    first = read_dump(sorted((run_dir / "dumps").glob("cycle_*.dump"))[0])
    finished = per_level[:-1]            # the last level may have been cut short
    rows, gradings = [], []
    for k, (f, paths) in enumerate(finished, start=1):
        path, splits = paths[-1]
        d = read_dump(path)
        e, n, mass, wt = _state(d)
        rows.append((f / wt, e, n, mass, splits))
        gradings.append((k, _diameters(d), np.asarray(d.particles["mass"], float)))
    return rows, gradings, first


_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def dem_cost(run_dir: Path):
    """(steps, wall seconds of LAMMPS' runs, microseconds per particle-step x ranks) from the
    ``Loop time`` lines of the run's LAMMPS log."""
    steps = seconds = work = 0.0
    for line in (Path(run_dir) / "lammps.log").read_text().splitlines():
        if m := _LOOP.match(line):
            s, p, n, a = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
            steps, seconds, work = steps + n, seconds + s, work + n * a / p
    return steps, seconds, (1e6 * seconds / work if work else float("nan"))


def _time_steps(run_dir: Path):
    """(first, last) ``timestep`` of the run's LAMMPS log (the driver shortens it after
    splits: docs/breakage.md 6c)."""
    steps = [float(line.split()[1]) for line in (run_dir / "lammps.log").read_text().splitlines()
             if line.startswith("timestep") and len(line.split()) == 2
             and not line.split()[1].startswith("$")]
    return (steps[0], steps[-1]) if steps else ()


def packing(run_dir, name=None) -> PackingRun:
    """The :class:`PackingRun` of a run directory (complete, or stopped: from its dumps)."""
    run_dir = Path(run_dir)
    record = _json(run_dir / "run.json") if (run_dir / "run.json").exists() else {}
    dts = _time_steps(run_dir)
    cost = dem_cost(run_dir)
    if (run_dir / "summary.json").exists():
        summary = _json(run_dir / "summary.json")
        lv = _rows(run_dir / "levels.csv")
        col = lambda k, t=float: np.array([t(r[k]) for r in lv])   # noqa: E731
        gradings = []
        for r in _rows(run_dir / "grading.csv"):
            if not gradings or gradings[-1][0] != int(r["level"]):
                gradings.append((int(r["level"]), [], []))
            gradings[-1][1].append(float(r["diameter"]))
            gradings[-1][2].append(float(r["passing"]))
        gradings = [(k, np.array(d), np.diff(np.concatenate([[0.0], p])) * summary["final_mass"])
                    for k, d, p in gradings]
        first = read_dump(sorted((run_dir / "dumps").glob("cycle_*.dump"))[0])
        return PackingRun(name or run_dir.name, col("bar_stress"), col("void_ratio"),
                          col("particles", int), col("mass"), col("broken", int), gradings,
                          first.n_particles, summary["initial_mass"],
                          bool(summary.get("complete", True)), record, int(col("broken", int)[-1]),
                          summary["shapes_added"], summary["failed_not_split"], dts, cost,
                          **_areas(run_dir, first, len(lv), lv))
    rows, gradings, first = _from_dumps(run_dir)
    if len(rows) < 1:
        raise ValueError(f"{run_dir.name}: no finished level yet (no summary.json, and its "
                         "LAMMPS log shows fewer than two bar force levels)")
    a = np.array(rows)
    broken = a[:, 4].astype(int)
    return PackingRun(name or run_dir.name, a[:, 0], a[:, 1], a[:, 2].astype(int), a[:, 3],
                      broken, gradings, first.n_particles,
                      float(np.sum(first.particles["mass"])), False, record,
                      int(broken[-1]), time_steps=dts, cost=cost,
                      **_areas(run_dir, first, len(rows)))


def single(run_dir) -> dict:
    """The deterministic single particle: its breakage.csv row and summary."""
    row = _rows(Path(run_dir) / "breakage.csv")[0]
    out = {k: row[k] for k in ("criterion", "level")}
    for k in ("strength", "brazilian_stress", "bar_reaction", "criterion_value", "crack_x",
              "crack_y", "normal_x", "normal_y", "area_parent", "area_minus", "area_plus",
              "mass_before", "mass_after"):
        out[k] = float(row[k])
    out["broke"] = row["broke"] == "1"
    out["screened_levels"] = int(row["screened_levels"])
    out["record"] = _json(Path(run_dir) / "run.json")
    return out


def weibull(run_dir, diameter) -> dict:
    """Survival statistics of a --single --n N run (breakage_analysis.survival_statistics),
    with the sorted breaking stresses."""
    rows = _rows(Path(run_dir) / "breakage.csv")
    s = np.sort([float(r["brazilian_stress"]) for r in rows if r["broke"] == "1"])
    out = survival_statistics(s, len(rows))
    out.update(diameter=diameter, stresses=s, record=_json(Path(run_dir) / "run.json"),
               max_mass_change=_json(Path(run_dir) / "summary.json")["max_mass_change"])
    return out


def grading_points(d, m, at):
    """(mass fraction passing, number of particles d >= D) at the sizes ``at``."""
    d, m = np.asarray(d, float), np.asarray(m, float)
    return (np.array([m[d < D].sum() for D in at]) / m.sum(),
            np.array([int(np.sum(d >= D)) for D in at]))
