"""Time and peak memory of ``pybsem.dump.read_dump`` on the synthetic lattice dumps of
``bench/stress_cli.py`` (1e4 and 1e5 octagons; made once into $BENCH_DUMPS and reused).

Usage: python bench/dump_read.py [--sizes 10000,100000] [--repeats 3]

Each repeat runs in a fresh process: CPU seconds of the read, and the process's peak
resident memory above what it held before the read (MiB).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

CHILD = r"""
import json, resource, sys, time
from pybsem.dump import read_dump
def rss():
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024
before = rss()
t0, c0 = time.perf_counter(), time.process_time()
d = read_dump(sys.argv[1])
t1, c1 = time.perf_counter(), time.process_time()
print(json.dumps(dict(wall=t1 - t0, cpu=c1 - c0, peak_mib=rss() - before,
                      particles=d.n_particles, contacts=d.n_contacts)))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    sys.path.insert(0, HERE)
    from stress_cli import make_dump

    for n in [int(x) for x in a.sizes.split(",")]:
        path = make_dump(n, lambda msg: print(msg, file=sys.stderr))
        runs = [json.loads(subprocess.run([sys.executable, "-c", CHILD, path], check=True,
                                          capture_output=True, text=True).stdout)
                for _ in range(a.repeats)]
        best = min(runs, key=lambda r: r["cpu"])
        print(f"N={n}: {best['contacts']} contact rows, {os.path.getsize(path) / 1e6:.1f} MB: "
              f"cpu {best['cpu']:.3f} s (wall {best['wall']:.3f} s), peak +"
              f"{best['peak_mib']:.0f} MiB (best of {a.repeats}; cpu of all: "
              f"{', '.join('%.3f' % r['cpu'] for r in runs)})")


if __name__ == "__main__":
    main()
