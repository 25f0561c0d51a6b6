#!/usr/bin/env python3
"""A/B of pair bsem settings on the scene of bench/dem.py, interleaved, 1 rank.

Variants: the default (friction with history, 24 history slots per atom), 16 history slots
(the per-atom slot array shrinks from 960 to 640 bytes: its cache footprint), and
frictionless (`mu 0`: no history at all). Answers how much of the cost, and of its growth
with N, is the contact history.

    python bench/dem_variants.py --sizes 1600 25600 --repeats 3
"""
import argparse
import json
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem  # noqa: E402

VARIANTS = {
    "default": lambda t: t,
    "slots16": lambda t: t.replace("thickness 1.0\n", "thickness 1.0 history_slots 16\n"),
    "frictionless": lambda t: t.replace(f"mu {dem.MU}", "mu 0.0"),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[400, 6400])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "dem_variants.json"))
    a = ap.parse_args(argv)
    wd = dem.workdir()
    out = []
    for n in a.sizes:
        files, W, nx = dem.scene_files(n, None)
        steps = dem.steps_for(n, False)
        res = {k: [] for k in VARIANTS}
        for rep in range(a.repeats):
            for name, f in VARIANTS.items():
                base = os.path.join(wd, f"var_{name}_{n}_{rep}")
                dem.inp_text_cache[base] = f(dem.input_ours(files["ours"], files["theta"], n, nx,
                                                            W, steps))
                load = os.getloadavg()[0]
                ok, wall, rc, tail = dem.run_lmp(base, base + ".log", 1, wd)
                p = dem.parse_log(base + ".log") if ok else None
                if not p:
                    print(f"{name} N={n}: failed {tail[-300:]}")
                    continue
                p["pss_cpu"] = n * p["steps"] / p["loop"] / (p["cpu_frac"] or 1.0)
                p["load"] = load
                p["maxrss_mb"] = dem.RSS[0]
                res[name].append(p)
                print(f"{name:12s} N={n}: {p['pss_cpu'] / 1e6:.3f} M particle-steps per CPU-s "
                      f"(CPU share {p['cpu_frac']:.2f}, RSS {dem.RSS[0]} MB, load {load:.1f})",
                      flush=True)
        row = dict(N=n, steps=steps)
        for name, rr in res.items():
            if rr:
                row[name] = dict(pss_cpu_median=statistics.median(r["pss_cpu"] for r in rr),
                                 maxrss_mb=statistics.median(r["maxrss_mb"] or 0 for r in rr),
                                 runs=rr)
        out.append(row)
        print(f"N={n}: " + ", ".join(f"{k} {row[k]['pss_cpu_median'] / 1e6:.3f}"
                                     for k in VARIANTS if k in row))
    with open(a.output, "w") as f:
        json.dump(dict(kind="dem_variants", rows=out), f, indent=1)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
