"""LAMMPS input text for pair bsem scenes: the commands every scene writes, in one place.

A scene's input is a sequence of blocks, each a function returning text (lines ending in a
newline) that the caller joins in the order LAMMPS needs::

    preamble()                          units si, dimension 2, atom_style sphere, ...
    box(xlo, xhi, ylo, yhi)             region + create_box (or the caller's read_data)
    shape_fix("shapes.txt", 2500.0)     fix bsem/shape (after the atoms exist)
    contact_model(kn=6e8, kt=1.2e7, mu=0.5, damp_normal=0.3, dt=1e-5, skin=0.005,
                  damp_local=0.7)       pair bsem, neighbour list, timestep, fix bsem/nve2d
    walls(xlo=0.0, xhi=0.3, ylo=0.0)    fix bsem/wall
    bar(y=0.1, force=-2e5, mass=10.0)   fix bsem/bar

Numbers are written by :func:`num` so that LAMMPS reads back exactly the double that was
given (the shortest round-trip form), integers as integers.
"""

from numbers import Integral, Real

__all__ = ["num", "preamble", "box", "shape_fix", "contact_model", "walls", "bar"]


def num(x):
    """``x`` as a LAMMPS number that reads back as the same value: an integer as written,
    a real number in Python's shortest round-trip form (``repr`` of the double)."""
    if isinstance(x, bool) or not isinstance(x, Real):
        raise TypeError(f"lammps_input: {x!r} is not a number")
    if isinstance(x, Integral):
        return str(int(x))
    return repr(float(x))


def preamble(atom_style="sphere", newton=False, processors=None):
    """The 2D settings every scene starts with: SI units, ``atom_style`` (``sphere`` for pair
    bsem), a box fixed in x and y, ``newton off`` (pair bsem needs it; ``newton=None`` leaves
    the LAMMPS default), velocities communicated with the ghosts, an atom map.
    ``processors`` (e.g. ``"* 1 1"``) adds a ``processors`` line."""
    text = f"units si\ndimension 2\natom_style {atom_style}\nboundary f f p\n"
    if newton is not None:
        text += f"newton {'on' if newton else 'off'}\n"
    text += "comm_modify vel yes\natom_modify map array\n"
    if processors:
        text += f"processors {processors}\n"
    return text


def box(xlo, xhi, ylo, yhi):
    """A simulation box [xlo, xhi] x [ylo, yhi] (thickness 1 in z, periodic) with one atom
    type."""
    return (f"region box block {num(xlo)} {num(xhi)} {num(ylo)} {num(yhi)} -0.5 0.5 units box\n"
            "create_box 1 box\n")


def shape_fix(path, density, thickness=None, fix_id="shapes"):
    """``fix bsem/shape``: the shape file and the material density (kg/m^3); thickness (m)
    when given."""
    text = f"fix {fix_id} all bsem/shape {path} density {num(density)}"
    if thickness is not None:
        text += f" thickness {num(thickness)}"
    return text + "\n"


def contact_model(kn, kt, mu, damp_normal, dt, skin, damp_local=0.0, dt_safety=None,
                  damp_viscous=None):
    """The contact model and the integrator: ``pair_style bsem`` (stiffnesses in N/m,
    friction coefficient, normal damping ratio, optional ``dt_safety``), a binned neighbour
    list of the given skin (m) rebuilt when needed, the time step (s) and ``fix bsem/nve2d``
    with Cundall's local damping (and the viscous drag rate in 1/s, when given)."""
    pair = f"pair_style bsem kn {num(kn)} kt {num(kt)} mu {num(mu)} damp_normal {num(damp_normal)}"
    if dt_safety is not None:
        pair += f" dt_safety {num(dt_safety)}"
    move = f"fix move all bsem/nve2d damp_local {num(damp_local)}"
    if damp_viscous is not None:
        move += f" damp_viscous {num(damp_viscous)}"
    return (f"{pair}\npair_coeff * *\nneighbor {num(skin)} bin\n"
            f"neigh_modify delay 0 every 1 check yes\ntimestep {num(dt)}\n{move}\n")


def walls(fix_id="box", **sides):
    """``fix bsem/wall`` with the given sides in order, e.g. ``walls(xlo=0.0, xhi=0.3,
    ylo=0.0)``."""
    if not sides:
        raise ValueError("lammps_input.walls: no wall given (xlo, xhi, ylo, yhi)")
    return f"fix {fix_id} all bsem/wall " + " ".join(f"{k} {num(v)}" for k, v in sides.items()) + "\n"


def bar(y, force, mass, damping=0.0, velocity=None, fix_id="bar"):
    """``fix bsem/bar``: the rigid bar at height y (m) pushed by ``force`` (N, negative:
    down), its mass (kg), viscous damping (N s/m) and optional starting velocity (m/s)."""
    text = (f"fix {fix_id} all bsem/bar y {num(y)} force {num(force)} mass {num(mass)} "
            f"damping {num(damping)}")
    if velocity is not None:
        text += f" velocity {num(velocity)}"
    return text + "\n"
