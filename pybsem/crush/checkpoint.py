"""The driver's state between cycles, saved beside a LAMMPS restart file so that a crushing
run continues where it stopped (``--restart-every``, ``--resume DIR``; docs/breakage.md 6c).

``DIR/restart/state.json`` is the commit point: it is written atomically after the
restart file it names is complete, and the previous restart file is removed after it.
It holds the command line of the run, the position in the loading programme (level,
cycle), the strengths of every particle by id, the state of the random generator, the
shape registry, the time step and its ratio, the counters and the outputs so far (the
breakage log, the per-level rows, the gradings, the progress lines). Floats are written
by ``json`` (shortest repr, read back to the same bits).
"""

from __future__ import annotations

import json
from pathlib import Path

from .._files import atomic_write_text

__all__ = ["STATE_VERSION", "state_path", "save_state", "load_state", "CheckpointError",
           "split_levels", "extend_levels"]

STATE_VERSION = 1


class CheckpointError(ValueError):
    """A restart directory that cannot be resumed (names the file and what is wrong)."""


def state_path(out) -> Path:
    return Path(out) / "restart" / "state.json"


def save_state(out, state: dict, restart_file: Path, rank=0):
    """Write ``state`` (JSON-able) naming ``restart_file`` as the commit point, then remove
    the older restart files of ``out/restart`` (rank 0 only)."""
    if rank != 0:
        return
    path = state_path(out)
    doc = dict(state, version=STATE_VERSION, restart_file=restart_file.name)
    atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
    for old in path.parent.glob("*.restart"):
        if old.name != restart_file.name:
            old.unlink()


def load_state(out) -> dict:
    path = state_path(out)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file (a crushing run writes it with "
                              "--restart-every N or --stop-after N)")
    try:
        doc = json.loads(path.read_text())
    except ValueError as exc:
        raise CheckpointError(f"{path}: not a state file of the crushing driver: {exc}") from None
    if doc.get("version") != STATE_VERSION:
        raise CheckpointError(f"{path}: state version {doc.get('version')!r}, this driver "
                              f"reads version {STATE_VERSION}")
    restart = path.parent / str(doc.get("restart_file"))
    if not restart.is_file():
        raise CheckpointError(f"{path}: its restart file {restart} does not exist")
    doc["restart_path"] = str(restart)
    return doc


def split_levels(argv):
    """(the command line without its ``--levels F1 .. Fk``, the words F1 .. Fk); no
    ``--levels``: (argv, [])."""
    argv = list(argv)
    if "--levels" not in argv:
        return argv, []
    i = argv.index("--levels")
    j = i + 1
    while j < len(argv) and not argv[j].startswith("--"):
        j += 1
    return argv[:i] + argv[j:], argv[i + 1:j]


def extend_levels(doc, levels):
    """``--resume DIR --levels F1 .. Fk``: the state ``doc`` continues past the end of its
    programme; F1 .. Fn must be its own n levels (n < k). Its levels and command line
    become the longer programme; a CheckpointError names what does not fit."""
    run = [float(f) for f in doc["levels"]]
    if len(levels) <= len(run) or list(levels[:len(run)]) != run:
        raise CheckpointError(f"--resume with --levels: the levels must begin with the run's "
                              f"own {len(run)} ({' '.join(repr(f) for f in run)}) and add at "
                              "least one")
    if any(not (f > 0) for f in levels[len(run):]):
        raise CheckpointError(f"--levels: bar force levels must be > 0 N, got "
                              f"{levels[len(run):]}")
    rest, _ = split_levels(doc["argv"])
    doc["argv"] = rest + ["--levels"] + [repr(f) for f in levels]
    doc["levels"] = list(levels)
