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


def main():
    lmp = os.environ.get("LMP", "lmp")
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
