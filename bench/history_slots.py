#!/usr/bin/env python3
"""What the width of fix bsem/shape's history array costs the DEM: the 1D compression
scene (inputs/compression1d.in, 25 x 20 grains) brought to its quasi-static state under
the bar, then ``--steps`` steps timed under twice the bar force (the packing compacts:
neighbour lists are rebuilt, LAMMPS sorts the atoms), with ``history_slots`` A and B in
interleaved pairs (the same steps, the same scene).

    python bench/history_slots.py [--slots 24 64] [--pairs 4] [--steps 20000]

Prints each run's CPU seconds and the ratio of the medians (B / A). The per-atom slots are
the history at run boundaries and when atoms migrate (the pair keeps its contacts per
neighbour-list entry), and LAMMPS' spatial sort moves them with their atoms: a wider array
costs memory traffic there only.
"""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pybsem.crush.packing import PackingSetup
from pybsem.crush.scene import Scene

REPO = Path(__file__).resolve().parents[1]


def timed(slots, steps, nx, nlayer):
    setup = PackingSetup(str(REPO / "inputs" / "compression1d.in"), "octahedral",
                         variables=(("nx", str(nx)), ("nlayer", str(nlayer)),
                                    ("hslots", str(slots))))
    with tempfile.TemporaryDirectory() as work:
        scene = Scene(setup, Path(work))
        try:
            scene.settle(25e3 * nx, 100, 10 ** 6)   # about 0.6 MPa on the packing's width
            scene.lmp.command("unfix stop")          # settle's fix halt
            scene.set_bar_force(50e3 * nx)
            cpu = time.process_time()
            scene.lmp.command(f"run {steps}")
            return time.process_time() - cpu
        finally:
            scene.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--slots", type=int, nargs=2, default=(24, 64), metavar=("A", "B"))
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--nx", type=int, default=25)
    ap.add_argument("--nlayer", type=int, default=20)
    a = ap.parse_args(argv)
    cpu = {s: [] for s in a.slots}
    for k in range(a.pairs):
        for s in (a.slots if k % 2 == 0 else a.slots[::-1]):
            cpu[s].append(timed(s, a.steps, a.nx, a.nlayer))
            print(f"history_slots {s}: {cpu[s][-1]:.2f} s of CPU for {a.steps} steps", flush=True)
    med = {s: float(np.median(v)) for s, v in cpu.items()}
    print(f"median CPU: {med[a.slots[0]]:.2f} s ({a.slots[0]} slots), {med[a.slots[1]]:.2f} s "
          f"({a.slots[1]} slots); ratio {med[a.slots[1]] / med[a.slots[0]]:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
