#!/usr/bin/env python3
"""Throughput of `python -m pybsem.stress` on uniaxial dumps, 1 and 2 ranks.

Makes the dumps first (inputs/uniaxial.in -var out DIR; skipped when present): the four
shapes at nx 8 (24 particles), and octagons at nx 20, 40, 80 (60, 120, 240 particles) for
the growth with N; larger sets are the 240-particle dump given k times (k snapshots).
Then runs the command (default options: grid 41, quadratic scheme) on each set, 1 and 2
ranks, interleaved, and reads its summary line (operators / particles / writing times)
and the peak memory (/usr/bin/time, 1 rank).

    python bench/stress_cli.py [--quick] [-o bench/results/stress.json]

Environment: LMP (default `lmp`), MPIEXEC (default `mpiexec`), BENCH_DUMPS (default
/tmp/bench_dumps), PYTHON (default this interpreter). pybsem is taken from this
repository (PYTHONPATH), not from an installed copy.
"""
import argparse
import json
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import dem  # noqa: E402

SUMMARY = re.compile(r"wrote (\S+): (\d+) particles from (\d+) dump\(s\), ([\d, ]+) points per "
                     r"particle, ([\d.]+) s on (\d+) rank\(s\) \((.*)\)")
PHASE = re.compile(r"(operators|particles|writing|figures) ([\d.]+) s")


def dumps_dir():
    d = os.environ.get("BENCH_DUMPS", "/tmp/bench_dumps")
    os.makedirs(d, exist_ok=True)
    return d


def make_dump(shape, nx, log=print):
    out = os.path.join(dumps_dir(), f"nx{nx}")
    path = os.path.join(out, f"uniaxial_{shape}.dump")
    if os.path.exists(path):
        return path
    cmd = dem.lmp_cmd() + ["-in", "inputs/uniaxial.in", "-var", "out", out, "-var", "shape",
                           shape, "-var", "nx", str(nx), "-log", "none", "-screen", "none"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if p.returncode != 0 or not os.path.exists(path):
        raise RuntimeError(f"uniaxial {shape} nx {nx} failed: {(p.stdout + p.stderr)[-1500:]}")
    log(f"dump {path}: {time.perf_counter() - t0:.1f} s")
    return path


def run_stress(files, ranks, out):
    env = dict(os.environ)
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("OMP_NUM_THREADS", "1")
    py = shlex.split(os.environ.get("PYTHON", sys.executable))
    cmd = py + ["-m", "pybsem.stress"] + files + ["-o", out]
    if ranks > 1:
        cmd = dem.mpiexec_cmd() + ["-n", str(ranks)] + cmd
    else:
        cmd = ["/usr/bin/time", "-f", "MAXRSS_KB %M"] + cmd
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    txt = p.stdout + p.stderr
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {txt[-1500:]}")
    m = SUMMARY.search(txt)
    r = dict(wall=wall, ranks=ranks)
    if not m:
        raise RuntimeError(f"no summary line in the output of {' '.join(cmd)}: {txt[-800:]}")
    r.update(particles=int(m.group(2)), points=m.group(4), total_s=float(m.group(5)))
    for name, val in PHASE.findall(m.group(7)):
        r[f"{name}_s"] = float(val)
    mm = re.search(r"MAXRSS_KB (\d+)", txt)
    if mm:
        r["maxrss_mb"] = int(mm.group(1)) / 1024
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "stress.json"))
    a = ap.parse_args(argv)
    reps = a.repeats or (1 if a.quick else 3)
    log = lambda s: print(s, flush=True)    # noqa: E731
    load0 = os.getloadavg()
    t_start = time.time()
    shapes = ["octagon", "disk"] if a.quick else ["octagon", "decagon", "dodecagon", "disk"]
    nxs = [8, 20] if a.quick else [8, 20, 40, 80]
    sets = []
    for s in shapes:
        sets.append((f"{s} nx8", [make_dump(s, 8, log)]))
    big = None
    for nx in nxs[1:]:
        p = make_dump("octagon", nx, log)
        sets.append((f"octagon nx{nx}", [p]))
        big = p
    if not a.quick:
        # k snapshots of the largest packing (the solver is built once, reused)
        for k in (4, 16):
            dd = os.path.join(dumps_dir(), f"copies{k}")
            os.makedirs(dd, exist_ok=True)
            files = []
            for i in range(k):
                f = os.path.join(dd, f"snap_{i:03d}.dump")
                if not os.path.exists(f):
                    shutil.copy(big, f)
                files.append(f)
            sets.append((f"octagon nx{nxs[-1]} x{k} snapshots", files))
    out_h5 = os.path.join(dumps_dir(), "bench_results.h5")
    rows = []
    for name, files in sets:
        res = {1: [], 2: []}
        for rep in range(reps):
            for nr in (1, 2):
                load = os.getloadavg()[0]
                r = run_stress(files, nr, out_h5)
                r["load"] = load
                res[nr].append(r)
                log(f"{name}: {nr} rank(s) rep {rep}: {r.get('particles')} particles, total "
                    f"{r.get('total_s')} s (operators {r.get('operators_s')}, particles "
                    f"{r.get('particles_s')}), wall {r['wall']:.1f} s, load {load:.1f}")
        row = dict(set=name, files=len(files))
        for nr in (1, 2):
            rr = res[nr]
            row[f"r{nr}"] = dict(
                runs=rr, particles=rr[0].get("particles"),
                total_s=statistics.median(x["total_s"] for x in rr),
                operators_s=statistics.median(x["operators_s"] for x in rr),
                particles_s=statistics.median(x["particles_s"] for x in rr),
                wall_s=statistics.median(x["wall"] for x in rr),
                maxrss_mb=statistics.median(x["maxrss_mb"] for x in rr) if "maxrss_mb" in rr[0]
                else None)
            p = row[f"r{nr}"]
            p["particles_per_s_total"] = p["particles"] / p["total_s"]
            p["particles_per_s_wall"] = p["particles"] / p["wall_s"]
        rows.append(row)
    out = dict(kind="stress", started=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t_start)),
               elapsed_s=time.time() - t_start, load_start=load0, load_end=os.getloadavg(),
               rows=rows)
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as f:
        json.dump(out, f, indent=1)
    log(f"wrote {a.output}")


if __name__ == "__main__":
    main()
