"""fix bsem/wall and fix bsem/bar against hand-computed forces (contact-model.md 4), the
quasi-static fix and compute bsem/contact/local on the same scenes."""

import math

import numpy as np
import pytest

from bsem_scenes import A, DISK, DISK_R, SQUARE, SQUARE_H, header, particles, physics, write_shapes
from pybsem.dump import read_dump

KN = 1e7


def rows_of(d, pid):
    C = d.contacts
    sel = C["id"] == pid
    return {k: np.asarray(v)[sel] for k, v in C.items()}


def test_disk_resting_on_bottom_wall_gets_kn_delta(lmp, tmp_path):
    write_shapes(tmp_path)
    delta = 2.5e-5
    y = DISK_R - delta
    script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(0.0, y, DISK, 0.0)])
              + physics(kn=KN) + """fix w all bsem/wall ylo 0.0
run 0
print "WALL $(f_w[1]:%.17g) $(f_w[2]:%.17g)"
write_contact_dump c.dump
""")
    r = lmp.run(script, tmp_path).check()
    d = read_dump(tmp_path / "c.dump")
    c = rows_of(d, 1)
    assert list(c["partner"]) == [-3] and list(c["role"]) == ["disk"]
    assert c["vertex"][0] == 0 and c["edge"][0] == -1
    assert c["delta"][0] == pytest.approx(delta, rel=1e-9)
    assert c["fy"][0] == pytest.approx(KN * delta, rel=1e-9) and c["fx"][0] == 0.0
    # the middle of the overlap: half an overlap below the wall line
    assert c["px"][0] == 0.0 and c["py"][0] == pytest.approx(-delta / 2, rel=1e-6)
    P = d.particles
    assert P["fy"][0] == pytest.approx(KN * delta, rel=1e-9) and P["torque"][0] == 0.0
    assert P["ncontacts"][0] == 1
    assert d.walls == {-3: ("ylo", 0.0)}
    line = [l for l in r.output.splitlines() if l.startswith("WALL")][-1].split()
    assert float(line[1]) == 0.0
    assert float(line[2]) == pytest.approx(-KN * delta, rel=1e-9)    # force on the wall


@pytest.mark.parametrize("wall,pos,centre", [
    ("xlo", 0.0, (SQUARE_H + A - 3e-5, 0.0)),
    ("xhi", 0.0, (-(SQUARE_H + A - 3e-5), 0.0)),
    ("ylo", 0.0, (0.0, SQUARE_H + A - 3e-5)),
    ("yhi", 0.0, (0.0, -(SQUARE_H + A - 3e-5))),
])
def test_square_vertices_on_a_wall(lmp, tmp_path, wall, pos, centre):
    """A slightly rotated square: its two vertices nearest the wall overlap by different
    amounts; forces, points and the torque against numpy."""
    write_shapes(tmp_path)
    theta = 0.001
    script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(centre[0], centre[1], SQUARE, theta)])
              + physics(kn=KN) + f"""fix w all bsem/wall {wall} {pos}
run 0
write_contact_dump c.dump
""")
    lmp.run(script, tmp_path).check()
    d = read_dump(tmp_path / "c.dump")
    # expected
    N = {"xlo": (1, 0), "xhi": (-1, 0), "ylo": (0, 1), "yhi": (0, -1)}[wall]
    N = np.array(N, float)
    s = np.array(centre)
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    core = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * SQUARE_H
    exp = []
    for k, v in enumerate(core):
        X = s + R @ v
        dist = N @ X - N @ np.array([pos, pos])
        delta = A - dist
        if delta > 0:
            p = X - (A - delta / 2) * N
            F = KN * delta * N
            exp.append((k, delta, p, F))
    assert len(exp) == 2
    c = rows_of(d, 1)
    assert sorted(c["vertex"]) == [e[0] for e in exp]
    tq = 0.0
    for k, delta, p, F in exp:
        j = list(c["vertex"]).index(k)
        assert c["role"][j] == "active" and c["edge"][j] == -1 and c["partner"][j] == -{
            "xlo": 1, "xhi": 2, "ylo": 3, "yhi": 4}[wall]
        assert c["delta"][j] == pytest.approx(delta, rel=1e-9)
        assert np.allclose([c["px"][j], c["py"][j]], p, rtol=0, atol=1e-15)
        assert np.allclose([c["fx"][j], c["fy"][j]], F, rtol=1e-9, atol=1e-9)
        r = p - s
        tq += r[0] * F[1] - r[1] * F[0]
    P = d.particles
    assert P["torque"][0] == pytest.approx(tq, rel=1e-9)
    assert tq != 0.0


def test_bar_on_one_particle_carries_the_bar_force(lmp, tmp_path):
    """A disk between the bottom wall and the bar: at rest the bar's reaction is exactly the
    applied force, both overlaps are F/kn and the criteria hold."""
    write_shapes(tmp_path)
    FY = -1000.0
    delta = -FY / KN
    script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(0.0, DISK_R, DISK, 0.0)])
              + physics(kn=KN, zeta=0.5, dt=1e-5, alpha=0.5) + f"""fix w all bsem/wall ylo 0.0
fix bar all bsem/bar y {2 * DISK_R + 1e-4!r} force {FY!r} mass 1.0 damping 3000
fix qs all bsem/quasistatic every 10
compute cl all bsem/contact/local
dump dl all local 20000 local.txt index c_cl[1] c_cl[2] c_cl[3] c_cl[4] c_cl[5] c_cl[6] c_cl[7] c_cl[8] c_cl[9] c_cl[10]
dump_modify dl format float %.17g
thermo_style custom step f_bar[1] f_bar[2] f_bar[3] f_w[2] f_qs f_qs[5]
run 20000
print "BAR $(f_bar[1]:%.17g) $(f_bar[2]:%.17g) $(f_bar[3]:%.17g) $(f_bar[4]:%.17g) $(f_bar[5]) $(f_w[2]:%.17g) $(f_qs) $(f_qs[6]:%.17g) $(f_qs[7]:%.17g)"
write_contact_dump c.dump
""")
    r = lmp.run(script, tmp_path).check()
    v = [l for l in r.output.splitlines() if l.startswith("BAR")][-1].split()[1:]
    ybar, vbar, react, applied, ncon, fwall, qs, ef, et = map(float, v)
    assert applied == FY and ncon == 1
    assert react == pytest.approx(-FY, rel=1e-9)
    assert fwall == pytest.approx(FY, rel=1e-9)     # the particle pushes the wall down
    assert ybar == pytest.approx(2 * DISK_R - 2 * delta, rel=1e-9)
    assert abs(vbar) < 1e-8
    assert qs == 1.0
    assert ef == pytest.approx(1e-6 * DISK_R * KN) and et == pytest.approx((1e-3 * DISK_R) ** 2 * 2e6)
    d = read_dump(tmp_path / "c.dump")
    assert d.quasistatic["flag"] == 1
    assert d.walls[-5][0] == "bar" and d.walls[-5][1] == pytest.approx(ybar, rel=1e-15)
    c = rows_of(d, 1)
    assert sorted(c["partner"]) == [-5, -3]
    j = list(c["partner"]).index(-5)
    assert c["fy"][j] == pytest.approx(FY, rel=1e-9) and c["py"][j] == pytest.approx(ybar + delta / 2)
    # compute bsem/contact/local: the same rows as the dump (role as a number)
    lines = (tmp_path / "local.txt").read_text().splitlines()
    k = max(i for i, l in enumerate(lines) if l.startswith("ITEM: ENTRIES"))
    rows = np.array([[float(x) for x in l.split()[1:]] for l in lines[k + 1:] if l.strip()])
    rows = rows[np.lexsort((rows[:, 1], rows[:, 0]))]
    assert rows.shape == (2, 10)
    dump_rows = np.column_stack([c["id"], c["partner"], c["px"], c["py"], c["fx"], c["fy"],
                                 np.full(2, 2.0), c["vertex"], c["edge"], c["delta"]])
    dump_rows = dump_rows[np.lexsort((dump_rows[:, 1], dump_rows[:, 0]))]
    assert np.array_equal(rows, dump_rows)


def test_walls_alone_do_nothing_far_away(lmp, tmp_path):
    """A particle far from every wall has no wall contact and no wall force."""
    write_shapes(tmp_path)
    script = (header((-0.1, 0.1, -0.1, 0.1)) + particles([(0.0, 0.0, SQUARE, 0.3)]) + physics()
              + """fix w all bsem/wall xlo -0.05 xhi 0.05 ylo -0.05 yhi 0.05
run 10
print "W $(f_w[1]) $(f_w[2]) $(f_w[3]) $(f_w[4]) $(f_w[5]) $(f_w[6]) $(f_w[7]) $(f_w[8])"
write_contact_dump c.dump
""")
    r = lmp.run(script, tmp_path).check()
    v = [l for l in r.output.splitlines() if l.startswith("W ")][-1].split()[1:]
    assert [float(x) for x in v] == [0.0] * 8
    d = read_dump(tmp_path / "c.dump")
    assert len(d.contacts["id"]) == 0
    assert sorted(d.walls) == [-4, -3, -2, -1]


def test_quasistatic_dump_keyword_and_skip(lmp, tmp_path):
    """fix bsem/quasistatic ... dump FILE writes the dump once, the first time the criteria
    hold; the scalar works in dump_modify skip and fix halt."""
    write_shapes(tmp_path)
    FY = -1000.0
    script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(0.0, DISK_R, DISK, 0.0)])
              + physics(kn=KN, zeta=0.5, dt=1e-5, alpha=0.5) + f"""fix w all bsem/wall ylo 0.0
fix bar all bsem/bar y {2 * DISK_R + 1e-4!r} force {FY!r} mass 1.0 damping 3000
fix qs all bsem/quasistatic every 50 dump qs.*.dump
variable qs equal f_qs
variable notqs equal 1-f_qs
dump d all custom 50 atoms.*.txt id x y
dump_modify d skip v_notqs
fix stop all halt 50 v_qs == 1 error continue
run 50000
print "STOP $(step) $(f_qs)"
run 1000
""")
    r = lmp.run(script, tmp_path).check()
    stop = int([l for l in r.output.splitlines() if l.startswith("STOP")][-1].split()[1])
    assert 0 < stop < 50000 and stop % 50 == 0
    files = sorted(tmp_path.glob("qs.*.dump"))
    assert [f.name for f in files] == [f"qs.{stop}.dump"]     # once, not again in the 2nd run
    d = read_dump(files[0])
    assert d.quasistatic["flag"] == 1 and d.timestep == stop
    # the atom dump wrote only quasi-static steps (the halt step and those of the 2nd run)
    steps = sorted(int(f.name.split(".")[1]) for f in tmp_path.glob("atoms.*.txt"))
    assert steps and steps[0] == stop


def test_untouched_packing_is_not_quasistatic_while_the_bar_is_free(lmp, tmp_path):
    """At rest with no contact every particle passes eqs. 30-31, but the bar is not in
    equilibrium (FY unbalanced): the flag is 0; with `bar no` it is 1."""
    write_shapes(tmp_path)
    script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(0.0, 0.02, DISK, 0.0)])
              + physics(kn=KN) + """fix w all bsem/wall ylo 0.0
fix bar all bsem/bar y 0.04 force -100 mass 1.0
fix qs all bsem/quasistatic every 10
fix qn all bsem/quasistatic every 10 bar no
run 0
print "QS $(f_qs) $(f_qs[1]) $(f_qs[5]) $(f_qs[10]) $(f_qs[11]) $(f_qn) $(f_qn[10])"
write_contact_dump c.dump
""")
    r = lmp.run(script, tmp_path).check()
    v = [float(x) for x in [l for l in r.output.splitlines() if l.startswith("QS")][-1].split()[1:]]
    assert v == [0.0, 0.0, 1.0, 100.0, 0.0, 1.0, 0.0]
    d = read_dump(tmp_path / "c.dump")
    assert d.quasistatic == dict(flag=0, max_force=0.0, max_torque=0.0, max_velocity=0.0,
                                 max_omega=0.0)


def test_frictionless_run_drops_wall_history(lmp, tmp_path):
    """A frictional run leaves tangential springs on the wall contacts; a run with mu = 0
    forgets them, so a later frictional run starts them from zero."""
    write_shapes(tmp_path)
    delta = 2.5e-5
    script = (header((-0.05, 0.05, -0.05, 0.05))
              + particles([(0.0, DISK_R - delta, DISK, 0.0, 0.01, 0.0, 0.0)])
              + physics(kn=KN) + """fix w all bsem/wall ylo 0.0
run 100
print "T1 $(f_w[1]:%.17g)"
pair_style bsem kn 1e7 kt 2e6 mu 0.0
pair_coeff * *
run 0
print "T2 $(f_w[1]:%.17g)"
pair_style bsem kn 1e7 kt 2e6 mu 0.5
pair_coeff * *
run 0
print "T3 $(f_w[1]:%.17g)"
""")
    r = lmp.run(script, tmp_path).check()
    val = {l.split()[0]: float(l.split()[1]) for l in r.output.splitlines()
           if l[:2] in ("T1", "T2", "T3") and len(l.split()) == 2}
    assert abs(val["T1"]) > 1.0            # the sliding disk loaded its tangential spring
    assert val["T2"] == 0.0 and val["T3"] == 0.0


def test_wall_history_forgotten_between_bounces_matches_reference(lmp, tmp_path):
    """A spinning disk and a square bouncing around a box of four walls with friction, no
    reneighbouring during the run (large skin): each wall contact starts its tangential
    spring from zero, as in the reference DEM (which forgets a contact's history the step
    it opens). The walls compact the history only for atoms in contact now or at the last
    evaluation, so a stale spring would show here."""
    from pybsem import dem
    write_shapes(tmp_path)
    n = 60000
    script = (header((0.0, 0.06, 0.0, 0.06))
              + particles([(0.015, 0.02, DISK, 0.0, 3.0, 1.9, 40.0),
                           (0.04, 0.04, SQUARE, 0.3, -2.6, 3.3, -25.0)])
              + physics(kn=1e8, mu=3.0, dt=1e-6) + """neighbor 0.06 bin
fix w all bsem/wall xlo 0.0 xhi 0.06 ylo 0.0 yhi 0.06
run 0
write_contact_dump c0.dump
""" + f"run {n}\n" + """write_contact_dump c1.dump
""")
    r = lmp.run(script, tmp_path).check()
    assert "Neighbor list builds = 0" in r.output
    d0 = read_dump(tmp_path / "c0.dump")
    d1 = read_dump(tmp_path / "c1.dump")
    scene = dem.Scene.from_dump(d0, dt=1e-6, backend="numba")
    scene.setup()
    nwall = 0
    for _ in range(n // 100):
        scene.step(100)
        nwall += int(np.sum(np.asarray(scene.result().contacts["partner"]) < 0))
    assert nwall >= 20    # several wall contacts on the way (sampled every 100 steps)
    P = d1.particles
    order = np.argsort(scene.ids)
    for col, ref in (("x", scene.positions[order, 0]), ("y", scene.positions[order, 1]),
                     ("vx", scene.velocity[order, 0]), ("vy", scene.velocity[order, 1]),
                     ("omega", scene.omega[order])):
        assert np.allclose(P[col], ref, rtol=1e-8, atol=1e-12), col


def test_contact_local_at_steps_inside_a_run(lmp, tmp_path):
    """compute bsem/contact/local used by dump local every 3 steps of a 10-step run: the rows
    at step 6 (not the setup, not the run's last step: the records are kept because the dump
    announced the step) equal the CONTACTS of write_contact_dump after a separate run 6."""
    write_shapes(tmp_path)
    FY = -1000.0
    body = (header((-0.05, 0.05, -0.05, 0.05))
            + particles([(0.0, DISK_R - 1e-5, DISK, 0.0, 0.3, 0.0, 5.0)])
            + physics(kn=KN, zeta=0.5, dt=1e-5) + f"""fix w all bsem/wall ylo 0.0
fix bar all bsem/bar y {2 * DISK_R - 1e-5!r} force {FY!r} mass 1.0 damping 3000
""")
    r = lmp.run(body + """compute cl all bsem/contact/local
dump dl all local 3 local.txt index c_cl[1] c_cl[2] c_cl[3] c_cl[4] c_cl[5] c_cl[6] c_cl[7] c_cl[8] c_cl[9] c_cl[10]
dump_modify dl format float %.17g
run 10
""", tmp_path).check()
    (tmp_path / "b").mkdir()
    write_shapes(tmp_path / "b")
    lmp.run(body + "run 6\nwrite_contact_dump c6.dump\n", tmp_path / "b").check()
    lines = (tmp_path / "local.txt").read_text().splitlines()
    k = [i for i, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP")]
    at6 = [i for i in k if lines[i + 1].strip() == "6"][0]
    start = next(i for i in range(at6, len(lines)) if lines[i].startswith("ITEM: ENTRIES")) + 1
    end = min([i for i in k if i > at6] + [len(lines)])
    rows = np.array([[float(x) for x in l.split()[1:]] for l in lines[start:end] if l.strip()])
    rows = rows[np.lexsort((rows[:, 1], rows[:, 0]))]
    d = read_dump(tmp_path / "b" / "c6.dump")
    C = d.contacts
    assert rows.shape[0] == len(C["id"]) == 2
    ref = np.column_stack([C["id"], C["partner"], C["px"], C["py"], C["fx"], C["fy"]])
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    assert np.array_equal(rows[:, :6], ref)


def _bar_matrix_radius(M, k, c, dt):
    """Spectral radius of one step of the bar's scheme (docs/commands/fix_bsem_bar.md) for
    M x'' = -k x - c v: the state (x_n, v_{n-1/2}), the two half kicks with the force of the
    evaluation at x_n and the half-step velocity: v' = v + dt (-k x - c v)/M, x' = x + dt v'."""
    a, b = -k / M, -c / M
    T = np.array([[1.0 + dt * dt * a, dt * (1.0 + dt * b)], [dt * a, 1.0 + dt * b]])
    return max(abs(np.linalg.eigvals(T)))


def _bar_warning(output):
    lines = [l for l in output.splitlines() if "WARNING: fix bar bsem/bar: the bar" in l]
    return lines


@pytest.mark.parametrize("approach", ["setup", "growth"])
def test_bar_time_step_stability_warning(lmp, tmp_path, approach):
    """A light bar on a square's two top vertices: k = 2 kn, c = C + 2 x 2 zeta sqrt(kn m).
    Below M_min = dt (k dt + 2c)/4 the run warns once, at the setup (bar in contact) or at the
    step the contacts appear (bar coming down), naming M, n_c and the limiting dt, which is
    the stability edge of the scheme's step matrix; at 2 M_min no warning."""
    write_shapes(tmp_path)
    kn, zeta, C, dt = KN, 0.3, 100.0, 1e-6
    top = SQUARE_H + A
    if approach == "setup":
        ybar, vbar, step, runs = top - 1e-6, 0.0, 0, "run 6\nrun 2\n"
    else:
        ybar, vbar, step, runs = top + 2.5e-6, -1.0, 3, "run 20\n"
    m = 1000.0 * ((2 * SQUARE_H) ** 2 + 8 * SQUARE_H * A + math.pi * A * A)    # density x area
    k, c = 2 * kn, C + 2 * 2 * zeta * math.sqrt(kn * m)
    M_min = dt * (k * dt + 2 * c) / 4

    def run(M):
        script = (header((-0.05, 0.05, -0.05, 0.05)) + particles([(0.0, 0.0, SQUARE, 0.0)])
                  + physics(kn=kn, zeta=zeta, dt=dt)
                  + f"fix bar all bsem/bar y {ybar!r} force 0.0 mass {M!r} damping {C!r} "
                  f"velocity {vbar!r}\n" + runs)
        return lmp.run(script, tmp_path).check().output

    M = 0.8 * M_min
    out = run(M)
    lines = _bar_warning(out)
    # once per run (setup: the first run's setup, then the second's)
    assert len(lines) == runs.count("run"), out[-3000:]
    w, z = math.sqrt(k / M), c / (2 * M * math.sqrt(k / M))
    dt_limit = (2 / w) * (math.sqrt(1 + z * z) - z)
    head = (f"WARNING: fix bar bsem/bar: the bar (mass M = {M:.6g} kg) on n_c = 2 contacts at "
            f"step {step} is unstable at dt = 1e-06 s: velocity-Verlet needs dt < "
            f"(2/w)(sqrt(1+z^2) - z) = ")
    assert lines[0].startswith(head), lines[0]
    words = lines[0][len(head):].split()
    assert float(words[0]) == pytest.approx(dt_limit, rel=1e-5)
    assert f"c = C + n_c 2 zeta sqrt(kn m) = {c:.6g} N s/m" in lines[0]
    assert f"a mass above {M_min:.6g} kg" in lines[0]
    # the printed limit is the scheme's: growing just above it, bounded just below
    assert _bar_matrix_radius(M, k, c, dt_limit * 1.001) > 1.0
    assert _bar_matrix_radius(M, k, c, dt_limit * 0.999) < 1.0
    assert dt_limit < dt
    assert _bar_matrix_radius(2 * M_min, k, c, dt) < 1.0
    assert not _bar_warning(run(2 * M_min))


@pytest.mark.parametrize("neigh", ["every 20 delay 0 check no", "once yes"])
def test_wall_contacts_do_not_depend_on_the_list_builds(lmp, tmp_path, neigh):
    """fix bsem/wall visits, between two list builds, only the atoms that were within the skin
    of reach at the last build (LAMMPS rebuilds before any atom moves half the skin), and
    every atom at every step when the lists are not built on displacement. A disk falling
    from 3 cm onto the floor and bouncing (3000 steps, many list builds on the way) ends in
    bitwise the same state with `check yes` as with `check no` or `once yes`."""
    write_shapes(tmp_path)

    def final(modify):
        script = (header((-0.05, 0.05, -0.05, 0.05))
                  + particles([(0.0, 0.04, DISK, 0.0, 0.5, -20.0, 3.0)]) + physics(kn=KN)
                  + f"neigh_modify {modify}\nfix w all bsem/wall ylo 0.0\nrun 3000\n"
                  + 'print "S $(x[1]:%.17g) $(y[1]:%.17g) $(vx[1]:%.17g) $(vy[1]:%.17g) '
                  + '$(f_w[2]:%.17g)"\n')
        out = lmp.run(script, tmp_path).check().output
        return [l for l in out.splitlines() if l.startswith("S ")][-1]

    ref = final("delay 0 every 1 check yes")
    assert float(ref.split()[4]) > 10.0    # it bounced: vy = +20 m/s less the damping's share
    assert final(neigh) == ref


def test_bar_warning_for_the_uniaxial_case(lmp, tmp_path):
    """docs/breakage.md's failing case: the 10 kg bar of inputs/uniaxial.in (kn 6e8, zeta 0.3,
    C 2e5, dt 1e-5) on 63 contacts with octagons of 3.14 kg (31 with a flat top edge, one
    with a vertex up): unstable below M_min = 10.15 kg (the limit 0.986e-5 s); no warning at
    dt = 0.98e-5 s or with M = 10.2 kg."""
    import shutil
    from pathlib import Path

    shutil.copy(Path(__file__).resolve().parents[1] / "inputs" / "shapes.txt", tmp_path / "shapes.txt")
    OCT, R, a, rho = 4, 0.019997198544229922, 0.001, 2500.0
    kn, zeta, C = 6e8, 0.3, 2e5
    parts = []
    for k in range(32):
        th = 0.0 if k == 31 else math.pi / 8      # 31 flat tops (2 contacts), one vertex up
        top = R if k == 31 else R * math.sin(3 * math.pi / 8)
        parts.append((0.05 * k, -top, OCT, th))    # every top at y = 0
    m = rho * 0.001256637061                       # the octagon's area (shapes.txt)
    k_bar, c = 63 * kn, C + 63 * 2 * zeta * math.sqrt(kn * m)

    def run(M, dt):
        script = (header((-0.05, 1.6, -0.05, 0.05)) + particles(parts, density=rho)
                  + physics(kn=kn, kt=1.2e7, zeta=zeta, dt=dt)
                  + f"fix bar all bsem/bar y {a - 1e-6!r} force 0.0 mass {M!r} damping {C!r}\n"
                  + "run 0\n")
        return _bar_warning(lmp.run(script, tmp_path).check().output)

    lines = run(10.0, 1e-5)
    assert len(lines) == 1
    w = math.sqrt(k_bar / 10.0)
    z = c / (2 * 10.0 * w)
    dt_limit = (2 / w) * (math.sqrt(1 + z * z) - z)
    assert dt_limit == pytest.approx(0.986e-5, rel=1e-3)
    assert lines[0].startswith("WARNING: fix bar bsem/bar: the bar (mass M = 10 kg) on n_c = 63 "
                               "contacts at step 0 is unstable at dt = 1e-05 s: velocity-Verlet "
                               f"needs dt < (2/w)(sqrt(1+z^2) - z) = {dt_limit:.6g} s"), lines[0]
    assert f"a mass above {1e-5 * (k_bar * 1e-5 + 2 * c) / 4:.6g} kg" in lines[0]
    assert not run(10.0, 0.98e-5)
    assert not run(10.2, 1e-5)
