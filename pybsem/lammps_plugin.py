"""Where the built LAMMPS plugin lives, and how Python code loads it.

The ``lammps`` wheel's ``lmp`` console script calls every entry point of the group
``lammps.plugins`` and puts the directories they return on ``LAMMPS_PLUGIN_PATH``, so a
plain ``lmp`` auto-loads ``bsemplugin.so`` with no ``plugin load`` line. Python code that
drives LAMMPS through the ``lammps`` module calls :func:`open_lammps` (or issues
``plugin load`` with :func:`plugin_path` itself).
"""

import ctypes
import os
from importlib import metadata
from pathlib import Path

PLUGIN_NAME = "bsemplugin.so"


def plugin_dir():
    """Directory holding ``bsemplugin.so`` (the ``lammps.plugins`` entry point)."""
    return str(Path(plugin_path()).parent)


def plugin_path():
    """Full path of the built ``bsemplugin.so``.

    Order: the environment variable ``BSEM_PLUGIN`` (a file), the ``lib/`` folder beside
    this module, then the installed ``pybsem`` distribution (so that running from a source
    checkout still finds the plugin that ``pip install .`` built).

    Raises
    ------
    FileNotFoundError
        If no built plugin is found.
    """
    candidates = []
    env = os.environ.get("BSEM_PLUGIN")
    if env:
        candidates.append(Path(env))
    candidates.append(Path(__file__).resolve().parent / "lib" / PLUGIN_NAME)
    try:
        candidates.append(Path(metadata.distribution("pybsem").locate_file(f"pybsem/lib/{PLUGIN_NAME}")))
    except metadata.PackageNotFoundError:
        pass
    for path in candidates:
        if path.is_file():
            return str(path)
    raise FileNotFoundError(
        f"{PLUGIN_NAME} not found (looked in: {', '.join(map(str, candidates))}); "
        "install pybsem with 'pip install .' so that the plugin is built, or set BSEM_PLUGIN"
    )


def preload_mpi():
    """Load the mpich wheel's ``libmpi.so.12`` globally (the lammps module needs it).

    Importing ``mpi4py.MPI`` does the same; this avoids initialising MPI for serial use.
    """
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return
    for f in files:
        if f.name == "libmpi.so.12":
            ctypes.CDLL(str(f.locate()), mode=ctypes.RTLD_GLOBAL)
            return


def open_lammps(cmdargs=None, comm=None):
    """A ``lammps.lammps`` instance with the pybsem plugin loaded.

    Parameters
    ----------
    cmdargs : list of str, optional
        LAMMPS command-line arguments (default: ``["-log", "none", "-screen", "none"]``).
    comm : mpi4py communicator, optional
        Passed to ``lammps(comm=...)`` for runs under ``mpiexec``.
    """
    if comm is None:
        preload_mpi()
    from lammps import lammps

    if cmdargs is None:
        cmdargs = ["-log", "none", "-screen", "none"]
    lmp = lammps(cmdargs=cmdargs, comm=comm) if comm is not None else lammps(cmdargs=cmdargs)
    # the lammps module may already have auto-loaded it from LAMMPS_PLUGIN_PATH
    if not lmp.has_style("command", "bsem_info"):
        lmp.command(f"plugin load {plugin_path()}")
    return lmp
