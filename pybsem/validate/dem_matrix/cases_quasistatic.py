"""Case ``quasistatic``: steps to the quasi-static criteria against the damping, on the
plugin (``inputs/uniaxial.in`` through the wheel's ``lmp``) and on the reference DEM
(``pybsem.dem.uniaxial_scene``)."""

import os
import re
import shutil
import tempfile
import time

from .scenes import OCTAGON, REPO, SimError, clean_message, plugin_available

QS_VARIANTS = (  # damp_local, damp_normal, damp_viscous (1/s)
    (0.7, 0.3, 50.0), (0.7, 0.3, 20.0), (0.7, 0.3, 0.0), (0.7, 0.0, 50.0), (0.0, 0.3, 50.0),
    (0.0, 0.3, 0.0), (0.0, 0.0, 50.0))


def uniaxial_drag_keyword():
    """How inputs/uniaxial.in applies its variable gamma: 'damp_viscous' (fix bsem/nve2d,
    a rate in 1/s) or 'fix viscous' (N s/m)."""
    try:
        with open(os.path.join(REPO, "inputs", "uniaxial.in")) as fh:
            text = fh.read()
    except OSError:
        return None
    return "damp_viscous" if "damp_viscous ${gamma}" in text else "fix viscous"


def _lmp_uniaxial(alpha, zeta, gamma, nx, maxsteps, shape, workdir, timeout=600):
    import subprocess
    import sys

    from ...lammps_plugin import plugin_path

    inp = os.path.join(REPO, "inputs", "uniaxial.in")
    shapes = os.path.join(REPO, "inputs", "shapes.txt")
    if not os.path.isfile(inp):
        raise FileNotFoundError(inp)
    import lammps

    lmp = os.path.join(os.path.dirname(lammps.__file__), "lmp")
    with open(os.path.join(workdir, "in.qs"), "w") as fh:
        fh.write(f"plugin load {plugin_path()}\ninclude {inp}\n")
    env = {k: v for k, v in os.environ.items() if k != "LAMMPS_PLUGIN_PATH"}
    env["LAMMPS_PLUGIN_PATH"] = ""
    env["OMP_NUM_THREADS"] = "1"
    env["LD_LIBRARY_PATH"] = os.path.join(sys.prefix, "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    cmd = [lmp, "-in", "in.qs", "-log", "none", "-nocite", "-var", "shape", shape,
           "-var", "nx", str(nx), "-var", "alpha", str(alpha), "-var", "zeta", str(zeta),
           "-var", "gamma", str(gamma),
           "-var", "maxsteps", str(maxsteps), "-var", "shapes", shapes,
           "-var", "out", os.path.join(workdir, "out")]
    t = time.time()
    out = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True,
                         timeout=timeout)
    wall = time.time() - t
    text = out.stdout + out.stderr
    m = re.search(r"uniaxial.in: shape \S+, step (\d+), time \S+ s, quasi-static (\d)", text)
    if out.returncode != 0 or m is None:
        tail = [ln for ln in text.splitlines() if "ERROR" in ln]
        raise SimError(tail[0] if tail else text[-500:])
    return int(m.group(1)), m.group(2) == "1", wall


def case_quasistatic(variants=QS_VARIANTS, nx=4, maxsteps=100000, shape="octagon",
                     reference=True):
    """Steps to the quasi-static criteria (`contact-model.md` 7 defaults, checked every 100 steps in
    the plugin's input, every 1000 in the reference) of 4 x 3 octagons under the bar."""
    rows = []
    kw = uniaxial_drag_keyword()
    if plugin_available() is None and kw is not None:
        d = tempfile.mkdtemp(prefix="bsem_qs_")
        try:
            for alpha, zeta, gamma in variants:
                drag = (f"damp_viscous {gamma:g} /s" if kw == "damp_viscous" else
                        f"fix viscous {gamma:g} N s/m")
                row = dict(code="plugin (inputs/uniaxial.in)", damp_local=alpha, damp_normal=zeta,
                           drag=drag)
                try:
                    steps, ok, wall = _lmp_uniaxial(alpha, zeta, gamma, nx, maxsteps, shape, d)
                    row.update(steps=steps if ok else f"no ({maxsteps})", wall_s=wall)
                except SimError as exc:
                    row.update(steps="error: " + clean_message(str(exc)), wall_s="")
                rows.append(row)
        finally:
            shutil.rmtree(d, ignore_errors=True)
    if reference:
        from ...dem import run_to_quasistatic, uniaxial_scene

        for alpha, zeta, gamma in variants:
            sc = uniaxial_scene(OCTAGON, n_per_layer=nx, layers=3, seed=1, damp_local=alpha,
                                damp_normal=zeta, damp_viscous=gamma)
            t = time.time()
            r = run_to_quasistatic(sc, max_steps=maxsteps, check_every=1000)
            rows.append(dict(code="reference (uniaxial_scene, seed 1)", damp_local=alpha,
                             damp_normal=zeta, drag=f"damp_viscous {gamma:g} /s",
                             steps=r.steps if r.reached else f"no ({maxsteps})",
                             wall_s=time.time() - t))
    return dict(name="quasistatic", rows=rows, nx=nx, maxsteps=maxsteps)


