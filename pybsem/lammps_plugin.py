"""Where the built LAMMPS plugin lives.

The ``lammps`` wheel's ``lmp`` console script calls every entry point of the group
``lammps.plugins`` and puts the directories they return on ``LAMMPS_PLUGIN_PATH``, so a
plain ``lmp`` auto-loads ``bsemplugin.so`` with no ``plugin load`` line.
"""

from pathlib import Path

PLUGIN_NAME = "bsemplugin.so"


def plugin_dir():
    """Directory holding ``bsemplugin.so`` (the ``lammps.plugins`` entry point)."""
    return str(Path(__file__).resolve().parent / "lib")


def plugin_path():
    """Full path of ``bsemplugin.so``; raises FileNotFoundError if it was not built."""
    path = Path(plugin_dir()) / PLUGIN_NAME
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: install pybsem with 'pip install .' so that the plugin is built"
        )
    return str(path)
