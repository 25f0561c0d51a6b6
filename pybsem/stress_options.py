"""The command line of ``python -m pybsem.stress``: its options (``--help``), their
parsing and their checks. The scheduling is :mod:`pybsem.stress`."""

from __future__ import annotations

import argparse
import os
import textwrap

from .stress_operator import UsageError

__all__ = ["PROG", "QUANTITIES", "POINT_MODES", "LAYOUTS", "DEFAULT_MAX_MEMORY",
           "build_parser", "parse_particle_list", "parse_quantities", "options_error"]

PROG = "python -m pybsem.stress"
QUANTITIES = ("sigma", "principal", "max_principal")
POINT_MODES = ("grid", "line", "centre")
LAYOUTS = ("stacked", "per-particle")
#: the default --max-memory (bytes)
DEFAULT_MAX_MEMORY = float(2**30)


def parse_particle_list(spec: str) -> list:
    """``"1,5,7-9"`` -> [1, 5, 7, 8, 9] (sorted, unique)."""
    out = set()
    for part in spec.replace(" ", "").split(","):
        if not part:
            continue
        try:
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if part[0] != "-" else (None, None)
                lo, hi = int(lo), int(hi)
                if hi < lo:
                    raise ValueError
                out.update(range(lo, hi + 1))
            else:
                out.add(int(part))
        except (TypeError, ValueError):
            raise UsageError(f"--particles: bad item {part!r} (expected e.g. 1,5,7-9)") from None
    if not out:
        raise UsageError("--particles: empty list")
    bad = [i for i in out if i <= 0]
    if bad:
        raise UsageError(f"--particles: ids must be > 0, got {bad[0]}")
    return sorted(out)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description=textwrap.fill(
            "Compute the sub-particle stress field of every particle of one or more contact "
            "dumps (docs/dump-format.md) with the boundary element method, and write them to "
            "one HDF5 file (docs/hdf5-format.md). Stresses in Pa, tension positive, forces "
            "per unit thickness (the dump's forces divided by its material thickness). One "
            "BEM solver per shape, reused for every particle of that shape and every dump "
            "(one batched call per shape and dump); the evaluation points are fixed per "
            "shape (local frame). Results are written as they are computed; an XDMF file "
            "next to the HDF5 file opens them in ParaView.", 79),
        epilog=(
            "examples:\n"
            f"  {PROG} out/contacts.dump -o results.h5 --plot\n"
            f"  {PROG} 'out/contacts_*.dump' --particles 1,5,7-9 --grid 61\n"
            f"  {PROG} out/contacts.dump --points centre --quantity max_principal\n"
            f"  mpiexec -n 4 {PROG} out/contacts.dump -o results.h5\n"
            "\n"
            "exit status: 0 success, 2 bad usage or a malformed dump (the message names the\n"
            "file and the line), 1 a failure while computing. No partial output is left.\n"
            "See docs/stress-command.md."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dumps", nargs="+", metavar="DUMP",
                   help="contact dump files or quoted glob patterns (one snapshot each)")
    p.add_argument("-o", "--output", default="results.h5",
                   help="HDF5 file to write (default results.h5), written atomically")
    g = p.add_argument_group("evaluation points (fixed per shape, local frame)")
    g.add_argument("--points", choices=POINT_MODES, default="grid",
                   help="grid: N x N over the shape's bounding box clipped to the BEM "
                        "boundary (default); line: N points on a line through the centroid; "
                        "centre: the centroid only")
    g.add_argument("--grid", type=int, default=41, metavar="N",
                   help="grid size N (points per side for grid, along the line for line; "
                        "default 41)")
    g.add_argument("--line-angle", type=float, default=0.0, metavar="DEG",
                   help="angle of the line from the local x axis, degrees (default 0)")
    g.add_argument("--trusted-only", action="store_true",
                   help="keep only the trusted points (inside the core polygon; disks: radius "
                        "R - l/2)")
    g = p.add_argument_group("selection and output")
    g.add_argument("--particles", metavar="LIST",
                   help="particle ids to compute, e.g. 1,5,7-9 (default: all)")
    g.add_argument("--quantity", default=None, metavar="Q[,Q...]",
                   help="what to store besides the global tensor and the global points "
                        "(which read_results derives everything else from): sigma (the "
                        "local tensor), principal (sigma_1, sigma_2 and the angle), "
                        "max_principal (sigma_1); comma-separated (default: nothing more). "
                        "--layout per-particle: what to store of sigma (local and global "
                        "tensors), principal, max_principal (default sigma,principal)")
    g.add_argument("--layout", choices=LAYOUTS, default="stacked",
                   help="HDF5 layout: stacked (default; format 2: one group per dump and "
                        "shape, chunked (k m, c) arrays, an id index, written as computed) "
                        "or per-particle (format 1: one group per particle, float64, held "
                        "in memory and written at the end); read either with "
                        "pybsem.results.read_results")
    g.add_argument("--precision", choices=("float32", "float64"), default="float32",
                   help="floating type of the stored per-point fields (default float32: "
                        "a relative rounding of 6e-8, far below the BEM's own error; "
                        "--layout per-particle is always float64)")
    g.add_argument("--direct-io", choices=("on", "off"), default="on",
                   help="write the bulk of the per-point rows with O_DIRECT, past the page "
                        "cache (default on; where the file system refuses it, e.g. tmpfs, "
                        "the rows go through the page cache as with off)")
    g.add_argument("--plot", action="store_true",
                   help="also draw sigma_xx, tau_xy, sigma_yy and the max principal stress "
                        "over the packing (global frame, trusted areas), one PNG each next to "
                        "the output file")
    g.add_argument("--require-quasistatic", action="store_true",
                   help="refuse a dump whose QUASISTATIC flag is 0 (default: warn)")
    g.add_argument("-q", "--quiet", action="store_true",
                   help="no progress and no summary on stderr (warnings and errors remain)")
    g = p.add_argument_group("BEM")
    g.add_argument("--scheme", default=None, metavar="NAME",
                   help="boundary displacement representation of the BEM: quadratic, linear "
                        "or constant (the paper's constant elements); default: the "
                        "library's default (quadratic)")
    g.add_argument("--load-model", choices=("paper", "point", "hertz"), default=None,
                   help="how contact forces enter the BEM: paper (uniform traction on the "
                        "element of the contact, the paper's rule), point (each force at "
                        "its contact point, exact resultant and moment, on the true "
                        "spheropolygon) or hertz (point, spread as a Hertz pressure and a "
                        "Mindlin shear; about 100x slower per particle); default: the "
                        "library's default (docs/bem.md)")
    g.add_argument("--mu", type=float, default=None, metavar="MU",
                   help="hertz: the friction coefficient of the Mindlin shear (default: "
                        "the library's, 0.5, the paper's)")
    g.add_argument("--R-star", type=float, default=None, metavar="R", dest="R_star",
                   help="hertz: effective contact radius, m (default: the sphero-radius; "
                        "disks: the radius)")
    g.add_argument("--shear-modulus", type=float, default=2e9, metavar="G",
                   help="shear modulus, Pa (default 2e9, the paper's)")
    g.add_argument("--poisson", type=float, default=0.2, metavar="NU",
                   help="Poisson's ratio (default 0.2)")
    g.add_argument("--plane", choices=("strain", "stress"), default="strain",
                   help="plane strain (default) or plane stress (nu -> nu/(1+nu)); the "
                        "stress of a traction-loaded particle depends on neither")
    g.add_argument("--element-length", type=float, default=None, metavar="L",
                   help="boundary element length, m (default: the sphero-radius, the "
                        "paper's rule; disks: --disk-elements)")
    g.add_argument("--disk-elements", type=int, default=300, metavar="N",
                   help="elements on a disk's inscribed polygon (default 300, the paper's)")
    g.add_argument("--max-memory", type=_parse_bytes, default=DEFAULT_MAX_MEMORY,
                   metavar="BYTES",
                   help="memory the dense BEM arrays of one shape may take, and the bound "
                        "of the batches' arrays, e.g. 4G, 500M or inf (no check; batches "
                        "stay at 32 MiB of results); default 1G. A shape above it is an "
                        "error (exit 1) naming the option to change")
    g.add_argument("--operator-cache", default=None, metavar="DIR",
                   help="directory of cached per-shape BEM operators, reused across runs "
                        "when the shape, material, scheme and points are unchanged "
                        "(default $PYBSEM_CACHE_DIR or ~/.cache/pybsem/operators); none: "
                        "no cache")
    return p


def _parse_bytes(text):
    """``"4G"``, ``"500M"``, ``"1e9"``, ``"inf"`` -> bytes (float)."""
    t = str(text).strip().lower()
    mult = 1.0
    for suffix, m in (("k", 2**10), ("m", 2**20), ("g", 2**30), ("t", 2**40)):
        if t.endswith(suffix + "ib"):
            t, mult = t[:-3], float(m)
            break
        if t.endswith(suffix + "b") or t.endswith(suffix):
            t, mult = t[:-len(suffix + "b") if t.endswith(suffix + "b") else -1], float(m)
            break
    try:
        v = float(t) * mult
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad size {text!r} (e.g. 4G, 500M, 1e9, inf)") \
            from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def parse_quantities(spec, layout):
    if spec is None:
        spec = "sigma,principal" if layout == "per-particle" else ""
    qs = [q.strip() for q in spec.split(",") if q.strip()]
    bad = [q for q in qs if q not in QUANTITIES]
    if bad or (not qs and layout == "per-particle"):
        raise UsageError(f"--quantity: unknown {bad[0] if bad else spec!r} (choose from "
                         f"{', '.join(QUANTITIES)})")
    return [q for q in QUANTITIES if q in qs]


def options_error(args):
    """The first bad option value, as a UsageError (None if all are good)."""
    if args.grid < 1:
        return UsageError(f"--grid must be >= 1, got {args.grid}")
    if not args.shear_modulus > 0:
        return UsageError(f"--shear-modulus must be > 0, got {args.shear_modulus}")
    if not -1.0 < args.poisson < 0.5:
        return UsageError(f"--poisson must be in (-1, 0.5), got {args.poisson}")
    if args.element_length is not None and not args.element_length > 0:
        return UsageError(f"--element-length must be > 0, got {args.element_length}")
    if args.mu is not None and not args.mu >= 0:
        return UsageError(f"--mu must be >= 0, got {args.mu}")
    if args.R_star is not None and not args.R_star > 0:
        return UsageError(f"--R-star must be > 0, got {args.R_star}")
    if args.disk_elements < 3:
        return UsageError(f"--disk-elements must be >= 3, got {args.disk_elements}")
    out_dir = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(out_dir):
        return UsageError(f"-o {args.output}: the directory {out_dir} does not exist")
    return None
