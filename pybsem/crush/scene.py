"""The running LAMMPS of a crushing run (docs/breakage.md 6c): the input and its contract,
a quasi-static run at a bar force, contact dumps, restart files, the history slots.

Every method is called by every rank in the same order (the LAMMPS commands are
collective); rank 0 writes the files LAMMPS does not write itself.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..dump import read_dump
from ..lammps_plugin import open_lammps

__all__ = ["Scene", "SceneError", "walls", "REQUIRED_FIXES", "HISTORY_NAME", "SLOT_VALUES"]

REQUIRED_FIXES = ("shapes", "bar", "qs")
HISTORY_NAME = "d2_bsem_history"     # fix bsem/shape's per-atom slots (contact_history.h)
SLOT_VALUES = 5                      # partner, code, dir, xi, stamp
DEFAULT_HISTORY_SLOTS = 24           # fix bsem/shape's default (a restart's state without one)
SETTLE_PIECE = 2e7                   # particle-steps in a piece of a quasi-static run


class SceneError(ValueError):
    """The input does not keep the driver's contract (names the input and what is missing)."""


def walls(dump, where):
    """(xlo, xhi, ylo, y_bar) of a dump; SceneError when one of them is missing."""
    w = dump.walls
    need = {-1: "xlo", -2: "xhi", -3: "ylo", -5: "bar"}
    missing = [n for k, n in need.items() if k not in w]
    if missing:
        raise SceneError(f"{where}: the scene has no {', '.join(missing)} wall (the driver "
                         "needs walls xlo, xhi, ylo and the bar)")
    return w[-1][1], w[-2][1], w[-3][1], w[-5][1]


class Scene:
    """LAMMPS with the input ``setup.input`` read. ``restart``: a restart file written by
    :meth:`write_restart`; the input then reads it (the contract's variable ``restart``)
    instead of building the scene, and ``step`` is the timestep it must come back at."""

    def __init__(self, setup, out: Path, comm=None, restart=None, step=None, n_dump=0,
                 history_slots=DEFAULT_HISTORY_SLOTS):
        log = out / "lammps.log"
        args = ["-log", "none" if restart else str(log), "-screen", "none", "-nocite"]
        # a restart's history array keeps its width: hslots (the contract's variable for
        # fix bsem/shape's history_slots) is the restart's, ahead of any other value
        variables = ([("hslots", str(int(history_slots))), ("resume", "1"),
                      ("restart", str(restart))] if restart else []) + list(setup.variables)
        for k, v in variables:
            args += ["-var", str(k), str(v)]
        self.comm = comm
        self.input = setup.input
        self.rank = comm.Get_rank() if comm is not None else 0
        self.lmp = open_lammps(args, comm=comm)
        self.out = out
        self.n_dump = int(n_dump)
        if restart:
            self.lmp.command(f"log {log} append")
        try:
            self.lmp.file(setup.input)
        except Exception as exc:
            raise SceneError(f"{setup.input}: LAMMPS stopped: {exc}") from None
        if restart and int(self.lmp.extract_global("ntimestep")) != int(step):
            raise SceneError(
                f"{setup.input}: the input did not read the restart file {restart} (timestep "
                f"{self.lmp.extract_global('ntimestep')}, the restart's {step}): the "
                "driver's contract asks for 'read_restart ${restart}' when the variable "
                "resume is 1 (inputs/crushing.in)")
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
        # the walls, before anything moves (a scene without walls loses its particles)
        self.first_dump = None
        if restart:
            # LAMMPS keeps the restart file's fix states until the first run and gives
            # them to every fix defined with their ID meanwhile: the driver's fresh bar
            # of each level (settle) would get the saved bar's damping force; run 0
            # (positions, velocities and history unchanged) lets them go
            self.run("0")
        else:
            self.first_dump = self.dump()
            walls(self.first_dump, setup.input)

    @classmethod
    def resumed(cls, setup, out: Path, state: dict, comm=None) -> "Scene":
        """The scene of a driver's saved ``state`` (pybsem.crush.checkpoint.load_state): its
        restart file, timestep, dump count and history slots (a state written before the
        slots were recorded: DEFAULT_HISTORY_SLOTS)."""
        return cls(setup, out, comm, restart=state["restart_path"], step=state["step"],
                   n_dump=state["n_dump"],
                   history_slots=state.get("history_slots", DEFAULT_HISTORY_SLOTS))

    def set_bar_force(self, force):
        """The bar at its position and velocity, now pushed down by ``force`` (N)."""
        c, v = self.lmp.command, self.lmp.extract_variable
        y, vel = float(v("yb")), float(v("vb"))
        c("unfix bar")
        c(f"fix bar all bsem/bar y {y!r} force {-float(force)!r} mass {self.bar_mass!r} "
          f"damping {self.bar_damping!r} velocity {vel!r}")

    def settle(self, force, qs_every, max_steps, progress=None, piece=None):
        """Run at bar force ``force`` (N, pushing down) until the quasi-static criteria hold.

        The run goes in pieces of ``piece`` steps (default: SETTLE_PIECE particle-steps, a
        multiple of ``qs_every``, 10,000 steps at most: some 20 s on one core); after each
        piece that has not settled, ``progress(steps, failing, n)`` is called (steps run so
        far, the bodies failing the criteria, the particles). The pieces after the first are
        continued with ``pre no`` (no new setup: the step after a piece is the one an
        unbroken run would take, to the last bit), so they change only when progress is
        told."""
        c, v = self.lmp.command, self.lmp.extract_variable
        self.set_bar_force(force)
        if "stop" in self.lmp.available_ids("fix"):
            c("unfix stop")
        c(f"fix stop all halt {qs_every} v_qs == 1 error continue")
        if piece is None:
            piece = int(SETTLE_PIECE / max(1, self.lmp.get_natoms()) // qs_every) * qs_every
            piece = min(10000, max(qs_every, piece))
        start, done = self.step, 0
        while done < max_steps:
            n, before = min(piece, max_steps - done), done
            self.run(f"{n}" if done == 0 else f"{n} pre no post no")
            done = self.step - start
            if v("qs") == 1.0 or done - before < n:
                break
            if progress is not None:
                progress(done, int(self.lmp.extract_fix("qs", 0, 1, 4)),
                         int(self.lmp.get_natoms()))
        if v("qs") != 1.0:
            raise RuntimeError(f"no quasi-static state within {max_steps} steps at bar force "
                               f"{force:.6g} N")

    def run(self, args: str):
        """LAMMPS' ``run ARGS``; an error LAMMPS stops with is a SceneError naming the input
        and the step (a particle with more contacts than history slots: how to raise them)."""
        try:
            self.lmp.command(f"run {args}")
        except Exception as exc:
            hint = ("; the crushing inputs set history_slots with the variable hslots: "
                    "--var hslots N" if "history_slots" in str(exc) else "")
            raise SceneError(f"{self.input}: LAMMPS stopped at step {self.step}: "
                             f"{exc}{hint}") from None

    def dump_path(self, k):
        return self.out / "dumps" / f"cycle_{k:04d}.dump"

    def dump(self, again=False):
        """Write and read the next contact dump (``again``: rewrite the last one)."""
        if not again:
            self.n_dump += 1
        path = self.dump_path(self.n_dump)
        if self.rank == 0:
            path.parent.mkdir(exist_ok=True)
        self.barrier()
        # the records of a fresh force evaluation (a run ended by fix halt may not keep
        # its last step's records); run 0 does not advance the tangential history
        self.run("0")
        self.lmp.command(f"write_contact_dump {path}")
        self.barrier()          # the file is complete before any rank reads it
        return read_dump(path)

    def barrier(self):
        if self.comm is not None:
            self.comm.Barrier()

    def write_restart(self, path: Path):
        """``write_restart`` (collective; rank 0 writes the file), complete on return."""
        if self.rank == 0:
            path.parent.mkdir(parents=True, exist_ok=True)
        self.barrier()
        tmp = path.with_name(path.name + ".part")
        self.lmp.command(f"write_restart {tmp}")
        self.barrier()
        if self.rank == 0:
            os.replace(tmp, path)
        self.barrier()

    @property
    def step(self) -> int:
        return int(self.lmp.extract_global("ntimestep"))

    @property
    def history_slots(self) -> int:
        """fix bsem/shape's history slots per atom (the width of its per-atom array)."""
        from lammps.constants import LMP_SIZE_COLS

        cols = int(self.lmp.extract_atom_size(HISTORY_NAME, LMP_SIZE_COLS))
        if cols <= 0 or cols % SLOT_VALUES:
            raise SceneError(f"{HISTORY_NAME} has {cols} columns, not a multiple of "
                             f"{SLOT_VALUES} (fix bsem/shape's history slots)")
        return cols // SLOT_VALUES

    def history(self) -> np.ndarray:
        """Every atom's history slots, (natoms, slots, 5), row k for atom id k + 1 (the ids
        are 1..natoms: fragments take the next id)."""
        n, slots = int(self.lmp.get_natoms()), self.history_slots
        data = self.lmp.gather(HISTORY_NAME, 1, slots * SLOT_VALUES)
        return np.ctypeslib.as_array(data).reshape(n, slots, SLOT_VALUES).copy()

    def set_history(self, h: np.ndarray):
        """Scatter ``h`` (as :meth:`history` returns it) to the atoms (collective)."""
        flat = np.ascontiguousarray(h, dtype=float).reshape(-1)
        self.lmp.scatter(HISTORY_NAME, 1, h.shape[1] * h.shape[2], np.ctypeslib.as_ctypes(flat))

    def close(self):
        self.lmp.close()
