#!/usr/bin/env python3
"""Profile the DEM time step with valgrind's callgrind (instruction counts).

Instruction counts do not depend on the load of the machine, so they also give a
load-independent ratio ours/theirs: instructions per particle-step inside the run loop
(`Verlet::run`, the setup excluded with --toggle-collect), for the scene of bench/dem.py.

    python bench/profile_dem.py [--n 400] [--steps 200] [-o bench/results/profile.json]
    python bench/profile_dem.py --cache-sim 25600 --styles ours --ll-size 524288

The cache model simulates L1 and a last level only; `--ll-size` sets that last level's
size in bytes (8-way, 64-byte lines), e.g. 524288 for one core's L2 share of this machine,
to count the misses that leave it (default: the host's last-level cache).

Needs valgrind and callgrind_annotate. Environment as bench/dem.py (LMP, BENCH_WORK).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem  # noqa: E402


def _short(fn):
    """A function name of callgrind_annotate without the directories of its object file."""
    return re.sub(r"\[([^\]]*/)([^/\]]+)\]", r"[\2]", fn)


def callgrind(style, n, steps, wd, cache_sim=False, ll_size=None):
    files, W, nx = dem.scene_files(n, None)
    base = os.path.join(wd, f"cg_{style}_{n}")
    if style == "ours":
        txt = dem.input_ours(files["ours"], files["theta"], n, nx, W, steps)
    else:
        txt = dem.input_theirs(files["theirs"], n, nx, W, steps)
    with open(base + ".in", "w") as f:
        f.write(txt)
    out = base + (".cachesim" if cache_sim else "") + ".callgrind"
    cmd = dem.lmp_cmd()
    # `env VAR=.. lmp`: valgrind goes right before the binary
    k = 0
    if cmd[0] == "env":
        k = 1
        while k < len(cmd) and "=" in cmd[k]:
            k += 1
    cmd = cmd[:k] + ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                     "--toggle-collect=*Verlet::run*"] + \
        (["--cache-sim=yes"] if cache_sim else []) + \
        ([f"--LL={ll_size},8,64"] if cache_sim and ll_size else []) + cmd[k:] + \
        ["-in", base + ".in", "-log", base + ".log", "-screen", "none"]
    t0 = time.time()
    p = subprocess.run(cmd, cwd=wd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-3000:])
    if cache_sim:
        return cache_summary(out, style, n, steps, time.time() - t0)
    ann = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=99", out],
                         capture_output=True, text=True).stdout
    annI = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=99", out],
                          capture_output=True, text=True).stdout
    m = re.search(r"([\d,]+)\s+\(100\.0%\)\s+PROGRAM TOTALS", ann)
    total = int(m.group(1).replace(",", "")) if m else None
    top = []
    for line in ann.splitlines():
        r = re.match(r"\s*([\d,]+)\s+\(\s*([\d.]+)%\)\s+(\S.*)$", line)
        if r and "PROGRAM TOTALS" not in line:
            top.append(dict(ir=int(r.group(1).replace(",", "")), pct=float(r.group(2)),
                            fn=_short(r.group(3))[:200]))
    incl = []
    for line in annI.splitlines():
        r = re.match(r"\s*([\d,]+)\s+\(\s*([\d.]+)%\)\s+(\S.*)$", line)
        if r and "PROGRAM TOTALS" not in line:
            incl.append(dict(ir=int(r.group(1).replace(",", "")), pct=float(r.group(2)),
                             fn=_short(r.group(3))[:200]))
    log = dem.parse_log(base + ".log")
    return dict(style=style, N=n, steps=steps, total_ir=total,
                ir_per_particle_step=total / (n * steps) if total else None,
                neighbors=log["neighbors"] if log else None,
                top_self=top[:25], top_inclusive=incl[:25], wall_s=time.time() - t0,
                annotate_file=os.path.basename(out))


def cache_summary(out, style, n, steps, wall):
    """Totals of the cache simulation: instructions, D1 and last-level data misses."""
    ann = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=99", out],
                         capture_output=True, text=True).stdout
    ev = re.search(r"Events shown:\s+(.*)", ann).group(1).split()
    tot = re.search(r"^\s*([\d,].*?)\s+PROGRAM TOTALS", ann, re.M).group(1)
    vals = [int(v.replace(",", "")) for v in re.findall(r"[\d,]+(?=\s|$)", tot)
            if v.replace(",", "")]
    vals = [v for v in re.findall(r"([\d,]+)\s*(?:\([^)]*\))?", tot)]
    nums = [int(v.replace(",", "")) for v in vals if v.replace(",", "").isdigit()]
    d = dict(zip(ev, nums))
    ps = n * steps
    res = dict(style=style, N=n, steps=steps, wall_s=wall, events=d,
               per_particle_step={k: v / ps for k, v in d.items()})
    # the functions with the most last-level data read misses
    rows = []
    for line in ann.splitlines():
        if ":" not in line or "PROGRAM TOTALS" in line:
            continue
        m = re.match(r"\s*((?:[\d,]+\s*(?:\([^)]*\))?\s+){%d})(\S.*)$" % len(ev), line)
        if m:
            nums = [int(x.replace(",", "")) for x in re.findall(r"([\d,]+)(?=\s*(?:\(|\s|$))",
                                                                  m.group(1))]
            if len(nums) == len(ev):
                rows.append(dict(zip(ev, nums), fn=_short(m.group(2))[:160]))
    if "DLmr" in ev:
        rows.sort(key=lambda r: -(r.get("DLmr", 0) + r.get("DLmw", 0)))
    res["top_ll_misses"] = rows[:10]
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--styles", nargs="+", default=["ours", "theirs"])
    ap.add_argument("--cache-sim", nargs="*", type=int, metavar="N",
                    help="instead: cache simulation of ours at these N (data misses per "
                         "particle-step), e.g. --cache-sim 400 6400")
    ap.add_argument("--ll-size", type=int, default=None, metavar="BYTES",
                    help="with --cache-sim: the simulated last-level cache size (8-way, "
                         "64-byte lines), e.g. 524288")
    ap.add_argument("-o", "--output", default=None)
    a = ap.parse_args(argv)
    wd = dem.workdir()
    if a.cache_sim:
        res = {}
        for n in a.cache_sim:
            st = max(5, int(a.steps * 400 / n))
            for style in a.styles:
                r = callgrind(style, n, st, wd, cache_sim=True, ll_size=a.ll_size)
                res[f"{style}_{n}"] = r
                pps = r["per_particle_step"]
                print(f"{style} N={n} ({st} steps): " + ", ".join(
                    f"{k} {v:.1f}" for k, v in pps.items()) + " per particle-step")
                for t in r["top_ll_misses"][:6]:
                    print(f"    LL misses {t.get('DLmr', 0) + t.get('DLmw', 0):>10}  {t['fn'][:100]}")
        out = a.output or os.path.join(HERE, "results", "cachesim.json")
        with open(out, "w") as f:
            json.dump(res, f, indent=1)
        print(f"wrote {out}")
        return
    a.output = a.output or os.path.join(HERE, "results", "profile.json")
    res = {}
    for st in a.styles:
        r = callgrind(st, a.n, a.steps, wd)
        res[st] = r
        print(f"{st}: {r['ir_per_particle_step']:.0f} instructions per particle-step "
              f"({r['total_ir']} in {a.steps} steps, {r['wall_s']:.0f} s under callgrind)")
        for t in r["top_self"][:12]:
            print(f"   {t['pct']:5.1f}%  {t['fn'][:110]}")
    if "ours" in res and "theirs" in res:
        res["ratio_ir_theirs_over_ours"] = (res["theirs"]["ir_per_particle_step"] /
                                            res["ours"]["ir_per_particle_step"])
        print(f"instructions per particle-step, theirs/ours: "
              f"{res['ratio_ir_theirs_over_ours']:.2f}")
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as f:
        json.dump(res, f, indent=1)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
