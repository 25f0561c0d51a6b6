#!/usr/bin/env python3
"""`python -m pybsem.stress` at 1e4 and 1e5 particles, 1 and 2 ranks: time, peak memory,
bytes per point.

The dumps are synthetic packings made here (no DEM run): N octagons (the paper's shape 4)
on a square lattice, each squeezed by its four neighbours (walls at the border), one
contact row per touching side, balanced; a dump of 1e5 particles has 4e5 contact rows
(written once into $BENCH_DUMPS, default /tmp/bench_dumps, and reused). Each case runs the
command with its default options (grid 41: 1265 points per octagon, quadratic scheme,
format 2 in float32) and reads its summary line: the phases (reading the dump, operators,
particles, writing), the peak memory of the largest rank, and the file's bytes per point.
The operator cache is cleared before the first run of each case ("cold": the operator is
built) and kept for the next ones ("warm").

    python bench/stress_cli.py [--sizes 10000,100000] [--repeats 2]
                               [-o bench/results/stress_scale.json] [--update-docs]

`--update-docs` rewrites the block `stress_scale` of docs/performance.md from the results.
Environment: MPIEXEC (default `mpiexec`), BENCH_DUMPS, PYTHON (default this interpreter).
pybsem is taken from this repository (PYTHONPATH).
"""
import argparse
import json
import math
import os
import re
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, REPO)

SUMMARY = re.compile(r"wrote (\S+): (\d+) particles from (\d+) dump\(s\), ([\d, ]+) points per "
                     r"particle, ([\d.]+) s on (\d+) rank\(s\) \((.*)\); peak memory (\d+) MiB")
PHASE = re.compile(r"(reading|operators|particles|writing|figures) ([\d.]+) s")
RANK_PHASES = re.compile(r"phases per rank \(rank 0, 1, \.\.\.\): (.*)")
RANK_PHASE = re.compile(r"(reading|operators|particles|writing|cpu) ([\d./]+) s")
MATERIAL = dict(kn=6e8, kt=1.2e7, mu=0.5, damp_normal=0.2, density=2500.0, thickness=1.0)


def lattice_dump(n, seed=1, force=1.0e3):
    """n octagons on a square lattice (spacing: twice the bounding radius plus nothing:
    neighbours' dilated boundaries touch along the lattice lines), random orientations,
    each pressed by its four neighbours or walls with ``force`` N along the lattice line
    through its centroid (balanced)."""
    from pybsem import dump as D
    from pybsem.shapes import paper_shapes

    octa = paper_shapes()[3]
    V, a = octa.vertices, octa.sphero_radius
    E = np.roll(V, -1, axis=0) - V
    nrm = np.column_stack([E[:, 1], -E[:, 0]]) / np.hypot(E[:, 0], E[:, 1])[:, None]
    h = np.einsum("ij,ij->i", V, nrm)   # distance of each edge line from the centroid
    side = 2.0 * octa.bounding_radius
    nx = int(math.ceil(math.sqrt(n)))
    ny = int(math.ceil(n / nx))
    th = np.random.default_rng(seed).uniform(-math.pi, math.pi, n)
    ids = np.arange(1, n + 1)
    ix, iy = (ids - 1) % nx, (ids - 1) // nx
    x, y = (ix + 0.5) * side, (iy + 0.5) * side
    c, s = np.cos(th), np.sin(th)
    cols = {k: [] for k in D.CONTACT_COLUMNS}
    for u, wall in (((1, 0), -2), ((-1, 0), -1), ((0, 1), -4), ((0, -1), -3)):
        ul = np.column_stack([c * u[0] + s * u[1], -s * u[0] + c * u[1]])   # local direction
        un = ul @ nrm.T
        dist = np.where(un > 1e-12, (h + a)[None, :] / np.where(un > 1e-12, un, 1.0), np.inf)
        e = np.argmin(dist, axis=1)              # the edge the ray leaves through
        r = dist[np.arange(n), e]
        nbx, nby = ix + u[0], iy + u[1]
        nb = nby * nx + nbx + 1
        inside = (nbx >= 0) & (nbx < nx) & (nby >= 0) & (nby < ny) & (nb <= n)
        v = np.argmax(ul @ V.T, axis=1)          # against a wall: the vertex facing it
        wl = V[v] + a * ul
        px = np.where(inside, x + r * u[0], x + c * wl[:, 0] - s * wl[:, 1])
        py = np.where(inside, y + r * u[1], y + s * wl[:, 0] + c * wl[:, 1])
        cols["id"].append(ids)
        cols["partner"].append(np.where(inside, nb, wall))
        cols["px"].append(px)
        cols["py"].append(py)
        cols["fx"].append(np.full(n, -force * u[0]))
        cols["fy"].append(np.full(n, -force * u[1]))
        cols["role"].append(np.where(inside, "passive", "active").astype(object))
        cols["vertex"].append(np.where(inside, -1, v))
        cols["edge"].append(np.where(inside, e, -1))
        cols["delta"].append(np.full(n, 1e-6))
    cat = {k: np.concatenate(v) for k, v in cols.items()}
    order = np.argsort(cat["id"], kind="stable")
    cat = {k: (list(v[order]) if k == "role" else v[order]) for k, v in cat.items()}
    walls = {-1: ("xlo", 0.0), -2: ("xhi", nx * side), -3: ("ylo", 0.0),
             -4: ("yhi", ny * side)}
    return D.ContactDump(
        timestep=1000, time=0.1, material=MATERIAL,
        quasistatic=dict(flag=1, max_force=0.0, max_torque=0.0, max_velocity=0.0,
                         max_omega=0.0),
        shapes=[octa], walls=walls,
        particles=dict(id=ids, shape=np.ones(n, int), x=x, y=y, theta=th), contacts=cat)


def dumps_dir():
    d = os.environ.get("BENCH_DUMPS", "/tmp/bench_dumps")
    os.makedirs(d, exist_ok=True)
    return d


def make_dump(n, log):
    from pybsem import dump as D

    path = os.path.join(dumps_dir(), f"lattice_{n}.dump")
    if not os.path.exists(path):
        t0 = time.perf_counter()
        D.write_dump(path, lattice_dump(n))
        log(f"made {path} ({os.path.getsize(path) / 1e6:.0f} MB) in "
            f"{time.perf_counter() - t0:.0f} s")
    return path


def run_stress(dump, ranks, out, cache, extra=()):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYBSEM_CACHE_DIR=cache)
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")
    cmd = shlex.split(os.environ.get("PYTHON", sys.executable)) + ["-m", "pybsem.stress", dump,
                                                                   "-o", out] + list(extra)
    if ranks > 1:
        cmd = shlex.split(os.environ.get("MPIEXEC", "mpiexec")) + ["-n", str(ranks)] + cmd
    load = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    txt = p.stdout + p.stderr
    m = SUMMARY.search(txt)
    if p.returncode != 0 or not m:
        raise RuntimeError(f"{' '.join(cmd)}: {txt[-1500:]}")
    npts = int(m.group(4).split(",")[0])
    r = dict(ranks=ranks, wall_s=wall, cpu_s=cpu, load=load, particles=int(m.group(2)), points=npts,
             total_s=float(m.group(5)), peak_mib=int(m.group(8)),
             bytes=os.path.getsize(out))
    r.update({f"{k}_s": float(v) for k, v in PHASE.findall(m.group(7))})
    per = RANK_PHASES.search(txt)
    if per:   # every rank's phases: the slowest rank's in the table
        r["per_rank"] = {k: [float(x) for x in v.split("/")]
                         for k, v in RANK_PHASE.findall(per.group(1))}
    r["bytes_per_point"] = r["bytes"] / (r["particles"] * npts)
    os.unlink(out)
    return r


def git_commit():
    """HEAD's short id (``pybsem_modified`` in the results says whether the tree differed)."""
    p = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                       text=True)
    return p.stdout.strip()


def table(res):
    """The markdown block of docs/performance.md."""
    loads = [r["load"] for case in res["cases"].values() for runs in case.values()
             for r in runs]
    out = [f"Measured {res['date']} at commit {res['commit']}"
           + (" (with uncommitted changes to pybsem)" if res.get("pybsem_modified") else "")
           + f"; load average {res['load_start']:.1f} at the start, {res['load_end']:.1f} at "
           f"the end, {min(loads):.1f}-{max(loads):.1f} at the starts of the runs (other "
           "work shared the 2 cores: wall times vary accordingly). 1 and 2 ranks run one "
           "after the other in each repeat. Default options; "
           "times from the command's summary line, median of the warm runs (cold: the first "
           "run, operator built); phases: the slowest rank's; CPU: user + system time of all "
           "the run's processes (less sensitive to the load than the wall time); peak memory "
           "of the largest rank.", "",
           "| particles | ranks | total, cold | total, warm | reading | operators (warm) | "
           "particles | writing | CPU (warm) | 2 ranks / 1 rank (warm) | peak memory | "
           "bytes per point |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    cpu_rows = []
    for n, case in sorted(res["cases"].items(), key=lambda kv: int(kv[0])):
        one = None
        for nr in ("1", "2"):
            runs = case.get(nr)
            if not runs:
                continue
            warm = runs[1:] or runs
            for r in warm:   # the slowest rank's phases
                for ph, v in r.get("per_rank", {}).items():
                    if ph != "cpu":   # CPU stays that of all the run's processes
                        r[f"{ph}_s"] = max(v)
            if nr == "1":
                cpu1 = statistics.median(r["cpu_s"] for r in warm)
            elif one and all("cpu" in r.get("per_rank", {}) for r in warm):
                busiest = statistics.median(max(r["per_rank"]["cpu"]) for r in warm)
                cpu_rows.append(f"| {int(n):,} | {cpu1:.1f} s | "
                                f"{statistics.median(sum(r['per_rank']['cpu']) for r in warm):.1f} s"
                                f" | {busiest:.1f} s | {cpu1 / busiest:.2f}x |")
            med = {k: statistics.median(r[k] for r in warm)
                   for k in ("total_s", "reading_s", "operators_s", "particles_s",
                             "writing_s", "cpu_s", "peak_mib", "bytes_per_point")}
            if nr == "1":
                one = med["total_s"]
            ratio = f"{one / med['total_s']:.2f}x" if nr == "2" and one else ""
            out.append(f"| {int(n):,} | {nr} | {runs[0]['total_s']:.1f} s | "
                       f"{med['total_s']:.1f} s | {med['reading_s']:.1f} s | "
                       f"{med['operators_s']:.2f} s | {med['particles_s']:.1f} s | "
                       f"{med['writing_s']:.1f} s | {med['cpu_s']:.1f} s | {ratio} | "
                       f"{med['peak_mib']:.0f} MiB | "
                       f"{med['bytes_per_point']:.1f} |")
    if cpu_rows:
        out += ["", "CPU time (load-insensitive): a 1-rank run's CPU against the CPU of each "
                "rank of a 2-rank run (from its start, Python's included, to the end of its "
                "work); their ratio is the speed-up of 2 ranks on 2 free cores, waits aside.",
                "", "| particles | 1 rank: CPU | 2 ranks: CPU of both | 2 ranks: CPU of the "
                "busiest rank | 1 rank / busiest rank |", "|---|---|---|---|---|"] + cpu_rows
    v = res.get("variant")
    if v and v["runs"]:
        n = str(v["size"])
        out += ["", f"Beside the warm runs of {int(n):,} particles, in the same repeats: the "
                f"default against `{v['args']}` (medians; wall times from the summary line).",
                "", f"| ranks | default: total | default: writing | default: CPU | "
                f"`{v['args']}`: total | writing | CPU | variant / default (total) |",
                "|---|---|---|---|---|---|---|---|"]
        for nr, runs in sorted(v["runs"].items()):
            base = res["cases"][n][nr][1:]
            mb = {k: statistics.median(r[k] for r in base) for k in ("total_s", "writing_s", "cpu_s")}
            mv = {k: statistics.median(r[k] for r in runs) for k in ("total_s", "writing_s", "cpu_s")}
            out.append(f"| {nr} | {mb['total_s']:.1f} s | {mb['writing_s']:.1f} s | "
                       f"{mb['cpu_s']:.1f} s | {mv['total_s']:.1f} s | {mv['writing_s']:.1f} s | "
                       f"{mv['cpu_s']:.1f} s | {mv['total_s'] / mb['total_s']:.2f} |")
    return "\n".join(out)


def update_docs(block, doc=os.path.join(REPO, "docs", "performance.md")):
    with open(doc) as f:
        txt = f.read()
    pat = re.compile(r"(<!-- BEGIN GENERATED: stress_scale -->\n).*?"
                     r"(<!-- END GENERATED: stress_scale -->)", re.S)
    if not pat.search(txt):
        raise SystemExit(f"{doc}: no block stress_scale")
    with open(doc, "w") as f:
        f.write(pat.sub(lambda m: m.group(1) + block + "\n" + m.group(2), txt))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--repeats", type=int, default=2, help="runs per case (the first cold)")
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "stress_scale.json"))
    ap.add_argument("--variant", default="--direct-io off", metavar="ARGS",
                    help="options of a variant run beside every warm run of the largest size, "
                         "in the same repeat (default: '--direct-io off'; '' for none)")
    ap.add_argument("--update-docs", action="store_true")
    a = ap.parse_args(argv)
    log = lambda s: print(s, flush=True)    # noqa: E731
    res = dict(kind="stress_scale", date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               commit=git_commit(), load_start=os.getloadavg()[0], cases={},
               pybsem_modified=bool(subprocess.run(
                   ["git", "status", "--porcelain", "--", "pybsem"], cwd=REPO,
                   capture_output=True, text=True).stdout.strip()))
    cache = os.path.join(dumps_dir(), "operator_cache")
    sizes = [int(x) for x in a.sizes.split(",")]
    variant = shlex.split(a.variant)
    if variant:
        res["variant"] = dict(args=a.variant, size=max(sizes), runs={})
    for n in sizes:
        dump = make_dump(n, log)
        case = res["cases"].setdefault(str(n), {})
        # the rank counts side by side, one after the other in each repeat (the machine's
        # load then weighs on both alike); the cache cleared before each count's first run
        for rep in range(a.repeats):
            for nr in [int(x) for x in a.ranks.split(",")]:
                if rep == 0:
                    shutil.rmtree(cache, ignore_errors=True)
                r = run_stress(dump, nr, os.path.join(dumps_dir(), f"out_{n}_{nr}.h5"), cache)
                case.setdefault(str(nr), []).append(r)
                log(f"{n} particles, {nr} rank(s), run {rep}: {r['total_s']:.1f} s "
                    f"(reading {r.get('reading_s')}, operators {r.get('operators_s')}, "
                    f"particles {r.get('particles_s')}, writing {r.get('writing_s')}), peak "
                    f"{r['peak_mib']} MiB, {r['bytes_per_point']:.1f} B/point, CPU "
                    f"{r['cpu_s']:.1f} s, load "
                    f"{r['load']:.1f}")
                if variant and rep > 0 and n == max(sizes):
                    r = run_stress(dump, nr, os.path.join(dumps_dir(), f"out_{n}_{nr}.h5"),
                                   cache, variant)
                    res["variant"]["runs"].setdefault(str(nr), []).append(r)
                    log(f"  with {a.variant}: {r['total_s']:.1f} s (writing "
                        f"{r.get('writing_s')}), CPU {r['cpu_s']:.1f} s, load {r['load']:.1f}")
    res["load_end"] = os.getloadavg()[0]
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as f:
        json.dump(res, f, indent=1)
    log(f"wrote {a.output}")
    block = table(res)
    print(block)
    if a.update_docs:
        update_docs(block)


if __name__ == "__main__":
    main()
