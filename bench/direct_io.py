#!/usr/bin/env python3
"""Writing a large file through the page cache against O_DIRECT (pybsem._direct_io), 1 and 2
processes, side by side: wall time and the writers' user and system CPU.

Each case pre-sizes a file of SIZE bytes in DIR and writes it in 32 MiB blocks with
``RangeWriter(direct=...)`` (the stress command's writer), one process writing it all or
two writing a half each at once (as two ranks write their rows); the modes alternate in
each repeat, and the file is removed after each case.

    python bench/direct_io.py [--size 2.5e9] [--repeats 2] [--dir /tmp]
"""
import argparse
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

BLOCK = 32 * 2 ** 20


def write_part(path, part, parts, size, direct):
    """One writer: bytes [part size/parts, (part+1) size/parts) of ``path``."""
    import numpy as np

    from pybsem._direct_io import RangeWriter

    lo, hi = part * size // parts, (part + 1) * size // parts
    data = memoryview(np.random.default_rng(part).integers(0, 256, BLOCK, dtype=np.uint8))
    w = RangeWriter(path, direct=direct)
    off = lo
    while off < hi:
        n = min(BLOCK, hi - off)
        w.pwrite(data[:n], off)
        off += n
    w.close()


def case(path, parts, size, direct):
    with open(path, "wb") as f:
        f.truncate(size)
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, __file__, "--part", str(i), str(parts),
                               path, str(size), str(int(direct))]) for i in range(parts)]
    if any(p.wait() for p in procs):
        raise SystemExit("a writer failed")
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    os.remove(path)
    return wall, ru1.ru_utime - ru0.ru_utime, ru1.ru_stime - ru0.ru_stime


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--part"]:
        part, parts, path, size, direct = argv[1:]
        write_part(path, int(part), int(parts), int(size), bool(int(direct)))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, default=2.5e9, help="bytes (default 2.5e9)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--dir", default="/tmp")
    a = ap.parse_args(argv)
    size = int(a.size) // 4096 * 4096
    path = os.path.join(a.dir, f"pybsem-bench-dio-{os.getpid()}.bin")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {size / 1e9:.2f} GB into "
          f"{a.dir}, load {os.getloadavg()[0]:.1f}")
    print("| repeat | mode | writers | wall (s) | user (s) | system (s) |")
    print("|---|---|---|---|---|---|")
    for rep in range(a.repeats):
        for parts in (1, 2):
            for direct in (False, True):
                wall, user, syst = case(path, parts, size, direct)
                print(f"| {rep} | {'O_DIRECT' if direct else 'page cache'} | {parts} | "
                      f"{wall:.2f} | {user:.2f} | {syst:.2f} |", flush=True)
    print(f"load {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
