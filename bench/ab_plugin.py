#!/usr/bin/env python3
"""A/B of plugin builds on the scene of bench/dem.py (pair bsem only), interleaved, 1 rank.

For checking a change of the plugin: build each version into a directory of its own, then

    python bench/ab_plugin.py --builds base=build/bench-base new=build/bench-new \
        --sizes 400 6400 --repeats 3

Each build runs the same input (LAMMPS_PLUGIN_PATH set to its directory; a
LAMMPS_PLUGIN_PATH in LMP is replaced). Without LMP the wheel's own binary runs, not the
`lmp` console script: that one puts the installed plugin first on the path, and LAMMPS
ignores a second plugin of the same styles, so every build would run the installed
plugin. Each run's log must show its build's plugin, and only that, loaded. Reports particle-steps per CPU-second (median) and
whether the final positions, orientations, velocities and forces are bitwise the same as
those of the first build.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem  # noqa: E402


def wheel_lmp_cmd():
    """The lammps wheel's binary with the library paths the console script would set
    (libpython's directory, the mpich wheel's libmpi), loading plugins only from
    LAMMPS_PLUGIN_PATH."""
    import sysconfig
    from importlib import metadata

    import lammps

    libs = [sysconfig.get_config_var("LIBDIR")]
    libs += [str(f.locate().parent) for f in metadata.files("mpich") or ()
             if "libmpi.so" in str(f)][:1]
    return ["env", "LD_LIBRARY_PATH=" + ":".join(libs),
            os.path.join(os.path.dirname(lammps.__file__), "lmp")]


def loaded_plugins(log):
    """The directories of the log's 'Loaded N plugins from DIR' lines."""
    with open(log) as f:
        return [line.split(" from ", 1)[1].strip() for line in f
                if line.startswith("Loaded ") and " plugins from " in line]


def run(cmd_words, plugin_dir, inp, log, cwd):
    words = [w for w in cmd_words if not w.startswith("LAMMPS_PLUGIN_PATH=")]
    env = dict(os.environ, LAMMPS_PLUGIN_PATH=plugin_dir)
    cmd = words + ["-in", inp, "-log", log, "-screen", "none"]
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    if p.returncode == 0:
        dirs = [os.path.realpath(d) for d in loaded_plugins(log)]
        if dirs != [os.path.realpath(plugin_dir)]:
            sys.exit(f"ab_plugin: {log} loaded the plugins of {dirs}, not only {plugin_dir}: "
                     "LAMMPS keeps the first plugin of a style, so this would not measure the "
                     "build; run the wheel's binary (unset LMP, docs/performance.md 1)")
    return p.returncode == 0, (p.stdout + p.stderr)[-1500:]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--builds", nargs="+", required=True, metavar="NAME=DIR")
    ap.add_argument("--sizes", type=int, nargs="+", default=[400, 6400])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "ab_plugin.json"))
    a = ap.parse_args(argv)
    # absolute: the runs start in the work directory
    builds = [(name, os.path.abspath(d)) for name, d in (b.split("=", 1) for b in a.builds)]
    words = dem.lmp_cmd() if "LMP" in os.environ else wheel_lmp_cmd()
    wd = dem.workdir()
    tag = time.strftime("%H%M%S")
    rows = []
    for n in a.sizes:
        files, W, nx = dem.scene_files(n, None)
        steps = dem.steps_for(n, False)
        res = {name: [] for name, _ in builds}
        same = {}
        for rep in range(a.repeats):
            for name, d in builds:
                base = os.path.join(wd, f"ab_{name}_{n}_{rep}_{tag}")
                txt = dem.input_ours(files["ours"], files["theta"], n, nx, W, steps)
                txt += (f"write_dump all custom {base}.state id x y d_theta vx vy omegaz fx fy "
                        "tqz modify format float %.17g sort id\n")
                with open(base + ".in", "w") as f:
                    f.write(txt)
                ok, tail = run(words, d, base + ".in", base + ".log", wd)
                p = dem.parse_log(base + ".log") if ok else None
                if not p:
                    print(f"{name} N={n}: failed: {tail}")
                    continue
                p["pss_cpu"] = n * p["steps"] / p["loop"] / (p["cpu_frac"] or 1.0)
                res[name].append(p)
                with open(base + ".state") as f:
                    state = f.read().split("ITEM: ATOMS", 1)[1]
                if rep == 0:
                    same[name] = state
                print(f"{name:10s} N={n}: {p['pss_cpu'] / 1e6:.3f} M particle-steps per CPU-s "
                      f"(CPU share {p['cpu_frac']:.2f})", flush=True)
        ref = same.get(builds[0][0])
        row = dict(N=n, steps=steps)
        for name, _ in builds:
            if res[name]:
                row[name] = dict(pss_cpu_median=statistics.median(r["pss_cpu"] for r in res[name]),
                                 bitwise_same_as_first=(same.get(name) == ref))
        b0 = row.get(builds[0][0], {}).get("pss_cpu_median")
        for name, _ in builds:
            if name in row and b0:
                row[name]["speedup_vs_first"] = row[name]["pss_cpu_median"] / b0
        rows.append(row)
        print(f"N={n}: " + ", ".join(
            f"{k} {row[k]['pss_cpu_median'] / 1e6:.3f} (x{row[k].get('speedup_vs_first', 0):.2f}, "
            f"same {row[k]['bitwise_same_as_first']})" for k, _ in builds if k in row), flush=True)
    with open(a.output, "w") as f:
        json.dump(dict(kind="ab_plugin", builds=dict(builds), rows=rows), f, indent=1)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
