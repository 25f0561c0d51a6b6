"""LAMMPS input pieces for the plugin tests (small scenes, written as text with
pybsem.lammps_input)."""

import math

from pybsem import lammps_input

# a disk of radius 1 cm, a square of core half-side 1 cm, a regular octagon; a = 1 mm
SHAPES = """# test shapes
version 1

shape disk
sphero_radius 0.01
vertices 1
0 0

shape square
sphero_radius 0.001
vertices 4
-0.01 -0.01
0.01 -0.01
0.01 0.01
-0.01 0.01

shape octagon
sphero_radius 0.001
vertices 8
""" + "".join(f"{0.0095 * math.cos(k * math.pi / 4):.17g} {0.0095 * math.sin(k * math.pi / 4):.17g}\n"
              for k in range(8))

DISK, SQUARE, OCTAGON = 1, 2, 3
DISK_R = 0.01
SQUARE_H = 0.01
A = 0.001


def write_shapes(directory):
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "shapes.txt"
    path.write_text(SHAPES)
    return path


def header(box, density=1000.0):
    """Units, atom style, the box (xlo, xhi, ylo, yhi); the ranks split the box along x only."""
    return lammps_input.preamble(processors="* 1 1") + lammps_input.box(*box)


def particles(parts, density=1000.0, shapes="shapes.txt"):
    """parts: list of (x, y, shape, theta[, vx, vy, omega]); creates them, fix bsem/shape."""
    s = ""
    for p in parts:
        s += f"create_atoms 1 single {p[0]!r} {p[1]!r} 0.0 units box\n"
    s += lammps_input.shape_fix(shapes, density)
    for k, p in enumerate(parts, start=1):
        s += f"set atom {k} i_shape {p[2]}\nset atom {k} d_theta {p[3]!r}\n"
        if len(p) > 4:
            s += f"set atom {k} vx {p[4]!r} vy {p[5]!r} omega 0 0 {p[6]!r}\n"
    return s


def physics(kn=1e7, kt=2e6, mu=0.5, zeta=0.0, dt=1e-6, alpha=0.0):
    """pair bsem, the neighbour list, the time step and fix bsem/nve2d."""
    return lammps_input.contact_model(kn=kn, kt=kt, mu=mu, damp_normal=zeta, dt=dt, skin=0.002,
                                      damp_local=alpha)


def packing(n_per_row=6, rows=4, seed=7, jitter=0.3, s=0.032):
    """A loose packing of mixed shapes on a grid, with random orientations, small random
    velocities: (parts, box). Spacing 0.032 m (bounding radii <= 0.0152)."""
    import random

    rnd = random.Random(seed)
    parts = []
    for j in range(rows):
        for i in range(n_per_row):
            x = (i + 0.5) * s + (0.25 * s if j % 2 else 0.0)
            y = (j + 0.5) * s
            shape = (DISK, SQUARE, OCTAGON)[(i + 2 * j) % 3]
            parts.append((x, y, shape, rnd.uniform(0, 2 * math.pi),
                          jitter * rnd.uniform(-1, 1), jitter * rnd.uniform(-1, 1),
                          10 * jitter * rnd.uniform(-1, 1)))
    width = (n_per_row + 0.25) * s
    height = rows * s
    return parts, (width, height)


def packing_scene(n_per_row=6, rows=4, seed=7, zeta=0.0, alpha=0.3, fy=-2000.0, dt=1e-5,
                  jitter=0.3, spacing=0.032, bar_velocity=-0.3):
    """A packing of mixed shapes in a box of three walls under the bar (friction on):
    the input text up to (not including) the first run. Fixes: shapes, move, box, bar."""
    parts, (width, height) = packing(n_per_row, rows, seed, jitter, spacing)
    return (header((-0.01, width + 0.01, -0.01, 2 * height))
            + particles(parts)
            + physics(kn=1e7, kt=2e6, mu=0.5, zeta=zeta, dt=dt, alpha=alpha)
            + lammps_input.walls(xlo=0.0, xhi=width, ylo=0.0)
            + lammps_input.bar(y=height, force=fy, mass=0.5, damping=4000, velocity=bar_velocity)
            + """thermo_style custom step ke f_bar[1] f_bar[3] f_box[6]
thermo 500
""")


OCT_HALF_WIDTH = 0.0095 * math.cos(math.pi / 8) + A    # flat to flat / 2 at theta = pi/8


def jammed_scene(nx=10, ny=6, overlap=2e-5, seed=3, zeta=0.2, alpha=0.5, fy=-5000.0, dt=1e-5,
                 twist=0.05, bar_damping=4000.0):
    """A jammed checkerboard of disks and octagons (flat faces along x and y, orientations
    pi/8 + up to +-twist) with every neighbour pair, wall and the bar overlapping by about
    `overlap`, at rest: loading is smooth, not collisional (so not chaotic). The input text
    up to the first run; fixes shapes, move, box, bar."""
    import random

    rnd = random.Random(seed)
    s = DISK_R + OCT_HALF_WIDTH - overlap
    parts = []
    for j in range(ny):
        for i in range(nx):
            if (i + j) % 2 == 0:
                parts.append((DISK_R + i * s, DISK_R + j * s, DISK, 0.0))
            else:
                parts.append((DISK_R + i * s, DISK_R + j * s, OCTAGON,
                              math.pi / 8 + rnd.uniform(-twist, twist)))
    # walls one overlap inside the outer particles (disks or octagons: the nearer surface)
    width = 2 * DISK_R + (nx - 1) * s - overlap
    height = 2 * DISK_R + (ny - 1) * s - overlap
    # the outermost particles are disks or octagons: both reach DISK_R or OCT_HALF_WIDTH < DISK_R
    # from their centre, so a wall at DISK_R - overlap from the outer centres touches the disks
    return (header((-0.01, width + 0.01, -0.01, 2 * height))
            + particles(parts)
            + physics(kn=1e7, kt=2e6, mu=0.5, zeta=zeta, dt=dt, alpha=alpha)
            + lammps_input.walls(xlo=overlap, xhi=width, ylo=overlap)
            + lammps_input.bar(y=height, force=fy, mass=0.5, damping=bar_damping)
            + """thermo_style custom step ke f_bar[1] f_bar[3] f_box[6]
thermo 500
""")
