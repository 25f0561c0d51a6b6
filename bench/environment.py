#!/usr/bin/env python3
"""Record the machine and versions next to the results (bench/results/environment.json)."""
import json
import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)


def sh(cmd):
    try:
        return subprocess.run(cmd, shell=True, capture_output=True, text=True,
                              timeout=60).stdout.strip()
    except Exception as e:    # pragma: no cover
        return f"({e})"


def version(mod):
    try:
        m = __import__(mod)
        return getattr(m, "__version__", "?")
    except Exception:
        return "not installed"


# how an environment variable's directory is named in the record (no machine paths)
_PATH_NAMES = {"LD_LIBRARY_PATH": "<Python's lib dir>", "LAMMPS_PLUGIN_PATH": "<plugin build dir>"}


def describe_command(cmd: str) -> str:
    """``cmd`` (e.g. ``$LMP``) without machine paths: ``VAR=/a/b`` becomes ``VAR=<...>``
    (named for the known variables), any other absolute path its last component."""
    words = []
    for w in cmd.split():
        var, eq, val = w.partition("=")
        if eq and val.startswith("/"):
            words.append(var + "=" + _PATH_NAMES.get(var, "<dir>"))
        elif w.startswith("/"):
            words.append(os.path.basename(w))
        else:
            words.append(w)
    return " ".join(words)


def without_machine_paths(text: str) -> str:
    """A recorded environment text with the ``run as:`` command described by
    :func:`describe_command` (records written before it carried the full paths)."""
    head, sep, cmd = text.partition("run as: ")
    if not sep:
        return text
    cmd, nl, rest = cmd.partition("\n")
    return head + sep + describe_command(cmd) + nl + rest


def main():
    lmp = describe_command(os.environ.get("LMP", "lmp"))
    lines = [
        f"date (UTC)     {time.strftime('%Y-%m-%d %H:%M', time.gmtime())}",
        f"load average   {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min; 2 cores)",
        sh("lscpu | grep -E 'Model name|^CPU\\(s\\)|Thread|Core|Socket|Hypervisor|L2|L3' "
           "| cut -c1-120"),
        sh("free -g | head -2"),
        f"kernel         {platform.release()}",
        f"python         {platform.python_version()}",
        f"numpy {version('numpy')}, scipy {version('scipy')}, numba {version('numba')}, "
        f"h5py {version('h5py')}, mpi4py {version('mpi4py')}",
        "BLAS           " + sh(f"{sys.executable} -c \"import numpy;c=numpy.show_config(mode='dicts');"
                              "print(c['Build Dependencies']['blas']['name'], "
                              "c['Build Dependencies']['blas'].get('version'))\""),
        "LAMMPS         " + sh(f"{sys.executable} -c \"import lammps;print(lammps.__version__)\"")
        + " (the lammps wheel), run as: " + lmp,
        "mpich          " + sh("pip show mpich 2>/dev/null | grep -i ^version"),
        "compiler       " + sh("g++ --version | head -1"),
        "valgrind       " + sh("valgrind --version"),
        "pybsem commit  " + sh(f"git -C {REPO} rev-parse --short HEAD")
        + (f" (plugin measured: a build of commit {os.environ['PLUGIN_COMMIT']})"
           if os.environ.get("PLUGIN_COMMIT") else ""),
    ]
    txt = "\n".join(lines)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "environment.json"), "w") as f:
        json.dump(dict(text=txt), f, indent=1)
    print(txt)


if __name__ == "__main__":
    main()
