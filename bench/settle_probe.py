#!/usr/bin/env python3
"""Why does a crushing run's quasi-static run not end? Run its next one from its restart.

    python bench/settle_probe.py out/breakage-validation/compression-scaled --steps 20000

Reads DIR/restart/state.json (a run of ``python -m pybsem.crush`` with --restart-every or
--stop-after; start it from the directory the run was started in), rebuilds the scene
from the restart as ``--resume`` does, applies the bar force of the level the run was at,
runs ``--steps`` steps and prints fix bsem/quasistatic's largest |sum F|, |sum tau|, |v|,
|omega| and the number of failing bodies, then the particles with the largest |sum tau|:
mass and inertia as LAMMPS holds them, the density scaling factor, |omega|, contacts.
With ``--every K`` it also prints, every K steps, how the run goes there: the translational
kinetic energy (in the masses LAMMPS holds, scaled ones included), the bodies failing each
criterion, how many of the particles failing |omega| are rattlers (no force, no torque:
only the drag of fix bsem/nve2d slows them), and the bar's position and velocity.
Writes nothing in DIR (the LAMMPS log and a contact dump go to --work).
"""
import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from pybsem.crush.__main__ import _parser
from pybsem.crush.checkpoint import load_state
from pybsem.crush.packing import PackingSetup
from pybsem.crush.scene import Scene
from pybsem.dump import read_dump


def trend(lmp, step):
    """One line: kinetic energy and the bodies failing each criterion at this step."""
    e_f, e_tau, e_v, e_w = (lmp.extract_fix("qs", 0, 1, i) for i in range(5, 9))
    ext = lmp.numpy.extract_atom
    m, v, f = ext("rmass"), ext("v")[:, :2], ext("f")[:, :2]
    omega, tau = ext("omega")[:, 2], ext("torque")[:, 2]
    fails = {"F": np.hypot(*f.T) > e_f, "tau": np.abs(tau) > e_tau,
             "v": np.hypot(*v.T) > e_v, "omega": np.abs(omega) > e_w}
    rattler = (np.hypot(*f.T) == 0.0) & (tau == 0.0)
    counts = " ".join(f"{k} {int(x.sum())}" for k, x in fails.items())
    return (f"step +{step}: kinetic energy {0.5 * np.sum(m * np.sum(v * v, axis=1)):.4g} J; "
            f"failing {counts}; of the omega ones rattlers {int((fails['omega'] & rattler).sum())}"
            f"; any {int(np.any(list(fails.values()), axis=0).sum())} of {len(m)}; bar at "
            f"{lmp.extract_variable('yb'):.6f} m, moving {lmp.extract_variable('vb'):.3g} m/s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", help="the crushing run's --out directory")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--every", type=int, default=0, help="print the trend every K steps "
                    "(default: only at the end)")
    ap.add_argument("--top", type=int, default=10, help="particles listed (default 10)")
    ap.add_argument("--work", default=None, help="where the log and dump go (default: a "
                    "temporary directory)")
    a = ap.parse_args(argv)
    doc = load_state(a.run)
    if doc.get("cwd") != os.getcwd():
        sys.exit(f"settle_probe: start it from {doc.get('cwd')} (the run's directory)")
    b = _parser().parse_args(doc["argv"])
    setup = PackingSetup(b.input, b.criterion, variables=tuple(map(tuple, b.var)))
    work = Path(a.work or tempfile.mkdtemp(prefix="settle_probe_"))
    work.mkdir(parents=True, exist_ok=True)
    sc = Scene.resumed(setup, work, doc)
    lmp = sc.lmp
    lmp.command(f"timestep {doc['dt']!r}")
    force = float(doc["levels"][doc["li"]])
    sc.set_bar_force(force)
    done = 0
    while a.every > 0 and done + a.every < a.steps:
        lmp.command(f"run {a.every}")
        done += a.every
        print(trend(lmp, done), flush=True)
    lmp.command(f"run {a.steps - done}")
    q = [lmp.extract_fix("qs", 0, 1, i) for i in range(11)]
    print(f"level {doc['li'] + 1} (bar {force:.6g} N), cycle {doc['cycle']}: after {a.steps} "
          f"steps |sum F| {q[0]:.3g} N, |sum tau| {q[1]:.3g} N m, |v| {q[2]:.3g} m/s, "
          f"|omega| {q[3]:.3g} rad/s, {int(q[4])} bodies failing; bar |FY + R| {q[9]:.3g} N")
    path = work / "probe.dump"
    lmp.command(f"write_contact_dump {path}")
    d = read_dump(path)
    p = d.particles
    factors = {int(k): v for k, v in doc.get("scaling", {}).get("factors", {}).items()}
    m = np.asarray(p["mass"], float)
    s = np.array([factors.get(int(i), 1.0) for i in d.ids])
    print(f"{d.n_particles} particles, {int(np.sum(s > 1))} with a density factor (up to "
          f"{s.max():.4g}); the masses LAMMPS holds sum to {m.sum() / np.sum(m / s):.4g} times "
          "the true mass")
    print("id  mass (kg)  inertia (kg m^2)  scale  |omega| (rad/s)  |sum tau| (N m)  contacts")
    for i in np.argsort(-np.abs(np.asarray(p["torque"], float)))[:a.top]:
        pid = int(d.ids[i])
        print(f"{pid} {p['mass'][i]:.4g} {p['inertia'][i]:.4g} {factors.get(pid, 1.0):.3g} "
              f"{abs(p['omega'][i]):.3g} {abs(p['torque'][i]):.3g} {int(p['ncontacts'][i])}")
    sc.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
