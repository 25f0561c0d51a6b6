"""The stress command's format-2 results (streamed, compact, shared by ranks), the operator
cache, the XDMF description, and read_results on format 1 and format 2 files."""

import math
import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import h5py  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pybsem import dump as D  # noqa: E402
from test_stress_cli import (_assert_same_results, disk_dump,  # noqa: E402
                             octagon_pack_dump, patch_dump, run_cli)

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
ALL = ["--quantity", "sigma,principal,max_principal"]
EPS32 = 2.0 ** -24  # float32's unit roundoff


@pytest.fixture(autouse=True)
def _operator_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PYBSEM_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "operators"))


@pytest.fixture
def dumps(tmp_path):
    D.write_dump(tmp_path / "d.dump", disk_dump(thetas=(0.7, -2.1, 0.3)))
    D.write_dump(tmp_path / "p.dump", patch_dump())
    D.write_dump(tmp_path / "pack.dump", octagon_pack_dump())
    return [tmp_path / "d.dump", tmp_path / "p.dump", tmp_path / "pack.dump"]


def _datasets(path):
    """{path: array} of every dataset and {path: attrs} of every object of a file."""
    out, attrs = {}, {}
    with h5py.File(path) as f:
        def visit(name, obj):
            attrs[name] = {k: np.asarray(v) for k, v in obj.attrs.items()}
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
        attrs["/"] = {k: np.asarray(v) for k, v in f.attrs.items()}
    return out, attrs


def _same_file(a, b, skip=("elapsed_s", "mpi_ranks", "command")):
    da, aa = _datasets(a)
    db, ab = _datasets(b)
    assert sorted(da) == sorted(db)
    for k in da:
        assert da[k].dtype == db[k].dtype and da[k].shape == db[k].shape, k
        assert np.array_equal(da[k], db[k], equal_nan=da[k].dtype.kind == "f"), k
    assert sorted(aa) == sorted(ab)
    for k in aa:
        assert sorted(aa[k]) == sorted(ab[k]), k
        for n in aa[k]:
            if n not in skip:
                assert np.array_equal(aa[k][n], ab[k][n]), (k, n)


def test_streamed_file_equals_in_memory_result(tmp_path, dumps, monkeypatch):
    """Format 2 (written batch by batch) holds, bit for bit, the numbers of the format-1
    per-particle file (held in memory and written at the end), read with read_results;
    and batches of 4 particles give the same file as one batch."""
    from pybsem import stress as S
    from pybsem.results import read_results

    args = [str(p) for p in dumps] + ["--grid", "11", "-q"] + ALL
    mem, st = tmp_path / "mem.h5", tmp_path / "st.h5"
    assert S.main(args + ["-o", str(mem), "--layout", "per-particle"]) == 0
    assert S.main(args + ["-o", str(st), "--precision", "float64"]) == 0
    ra, rb = read_results(mem), read_results(st)
    assert len(ra) == 3 + 2 + 23
    _assert_same_results(ra, rb)
    monkeypatch.setattr(S, "BATCH_MAX", 4)
    small = tmp_path / "small.h5"
    assert S.main(args + ["-o", str(small), "--precision", "float64"]) == 0
    _same_file(st, small)
    with h5py.File(st) as f:
        assert f.attrs["format_version"] == 2 and f.attrs["precision"] == "float64"
        g = f["dumps/2/stacked/octagon"]
        m = g.attrs["points_per_particle"]
        assert g["sigma_global"].shape == (23 * m, 3) and g["sigma_global"].chunks[1] == 3
        assert g["points_global"].dtype == np.float64 and g["theta"].shape == (23,)


def test_direct_io_off_writes_the_same_file(tmp_path, dumps):
    """--direct-io off (every row through the page cache) and the default (the aligned
    bulk with O_DIRECT) write the same datasets and attributes."""
    from pybsem import stress as S

    on, off = tmp_path / "on.h5", tmp_path / "off.h5"
    assert S.main([str(p) for p in dumps] + ["-o", str(on), "--quiet"]) == 0
    assert S.main([str(p) for p in dumps] + ["-o", str(off), "--quiet", "--direct-io",
                                             "off"]) == 0
    _same_file(on, off)


def test_float32_within_its_bound(tmp_path, dumps):
    """The default float32 file: each stored component within 2^-24 of the float64 value
    (relative); what read_results derives (local tensor, principal stresses) within 2^-22
    of the point's largest component; the pose and points exact."""
    from pybsem.results import read_results

    args = [*dumps, "--grid", "11", "-q"]
    f32, f64 = tmp_path / "f32.h5", tmp_path / "f64.h5"
    assert run_cli(*args, "-o", f32).returncode == 0
    assert run_cli(*args, "-o", f64, "--precision", "float64").returncode == 0
    rounded = 0.0
    with h5py.File(f32) as a, h5py.File(f64) as b:
        assert a.attrs["precision"] == "float32"
        for k in ("0", "1", "2"):
            for g in a[f"dumps/{k}/stacked"]:
                va = a[f"dumps/{k}/stacked/{g}/sigma_global"][()]
                vb = b[f"dumps/{k}/stacked/{g}/sigma_global"][()]
                assert va.dtype == np.float32 and vb.dtype == np.float64
                err = np.abs(va.astype(float) - vb)
                assert np.all(err <= EPS32 * np.abs(vb)), (k, g, (err / np.abs(vb)).max())
                rounded = max(rounded, float(err.max()))
    assert rounded > 0  # really rounded
    ra, rb = read_results(f32), read_results(f64)
    assert list(ra) == list(rb)
    worst = 0.0
    for key in ra:
        scale = np.abs(rb[key]["sigma_global"]).max(axis=-1)[:, None]
        for name in ("sigma", "sigma_global", "principal"):
            d = np.abs(ra[key][name] - rb[key][name])
            assert np.all(d <= 2.0 ** -22 * scale), (key, name)
            worst = max(worst, float(np.max(d / np.where(scale > 0, scale, 1.0))))
        for name in ("points_global", "theta", "position", "imbalance_force"):
            assert np.array_equal(ra[key][name], rb[key][name]), (key, name)
    assert 1e-9 < worst < 2.0 ** -22


def test_bytes_per_point(tmp_path):
    """The default file stores about 20 bytes per point (the global tensor and the
    global points in float32), per-particle values aside."""
    D.write_dump(tmp_path / "pack.dump", octagon_pack_dump(n=60))
    out = tmp_path / "o.h5"
    assert run_cli(tmp_path / "pack.dump", "-o", out, "-q").returncode == 0
    with h5py.File(out) as f:
        g = f["dumps/0/stacked/octagon"]
        npts = g["sigma_global"].shape[0]
        assert npts == 60 * g.attrs["points_per_particle"]
    per_point = os.path.getsize(out) / npts
    assert 20 <= per_point <= 30, per_point


def test_two_ranks_equal_one_rank_format2(tmp_path, dumps):
    if shutil.which("mpiexec") is None:
        pytest.skip("mpiexec is not on PATH")
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    args = [*dumps, "--grid", "11", "-q", *ALL]
    assert run_cli(*args, "-o", one).returncode == 0
    r = run_cli(*args, "-o", two, mpi=2)
    assert r.returncode == 0, r.stderr
    _same_file(one, two)
    with h5py.File(two) as f:
        assert f.attrs["mpi_ranks"] == 2


def _tmp_files(d):
    return [n for n in os.listdir(d) if n.endswith(".tmp")]


@pytest.mark.parametrize("earlier", [False, True])
def test_sigkill_while_writing_leaves_nothing(tmp_path, earlier):
    """SIGKILL while the results are being written: no file at the output path (or the
    earlier one unchanged, byte for byte), its XDMF likewise."""
    dd = tmp_path / "dumps"
    dd.mkdir()
    D.write_dump(dd / "pack.dump", octagon_pack_dump(n=23))
    files = []
    for i in range(40):  # many snapshots: the run writes for several seconds
        shutil.copy(dd / "pack.dump", dd / f"s_{i:03d}.dump")
        files.append(dd / f"s_{i:03d}.dump")
    out = tmp_path / "o.h5"
    old = b""
    if earlier:
        assert run_cli(dd / "pack.dump", "-o", out, "-q", "--grid", "7").returncode == 0
        old = out.read_bytes() + b"|" + out.with_suffix(".xdmf").read_bytes()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "pybsem.stress", *map(str, files), "-o", str(out), "-q",
           "--grid", "41"]
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    seen = 0
    while time.time() - t0 < 300 and p.poll() is None:
        tmps = _tmp_files(tmp_path)
        h5tmp = [n for n in tmps if n.startswith(".o.h5.")]
        if h5tmp:
            size = os.path.getsize(tmp_path / h5tmp[0])
            if size > 0 and seen and size > seen:  # growing: rows being written
                break
            seen = size or seen
        time.sleep(0.05)
    assert p.poll() is None, "the run ended before it could be killed"
    p.send_signal(signal.SIGKILL)
    p.wait()
    if earlier:
        assert out.read_bytes() + b"|" + out.with_suffix(".xdmf").read_bytes() == old
    else:
        assert not out.exists() and not out.with_suffix(".xdmf").exists()
    assert _tmp_files(tmp_path)  # the killed run's temporary file (not at the output path)


def test_operator_cache_hit_equals_miss_and_corrupt_entry_rebuilt(tmp_path, dumps,
                                                                  monkeypatch, capsys):
    from pybsem import stress as S
    from pybsem import stress_operator

    cache = tmp_path / "cache"
    args = [str(dumps[0]), str(dumps[1]), "--grid", "9", "-q", "--operator-cache",
            str(cache)]
    miss, hit = tmp_path / "miss.h5", tmp_path / "hit.h5"
    assert S.main(args + ["-o", str(miss)]) == 0
    entries = sorted(cache.iterdir())
    assert len(entries) == 2 and all(e.suffix == ".op" for e in entries)  # disk, octagon

    def no_build(*a, **k):
        raise AssertionError("built although cached")

    with monkeypatch.context() as mp:
        mp.setattr(stress_operator.ShapeOperator, "__init__", no_build)
        assert S.main(args + ["-o", str(hit)]) == 0
    _same_file(miss, hit)
    assert "cache" not in capsys.readouterr().err
    # a corrupted payload byte: detected (checksum), rebuilt, stored again
    blob = bytearray(entries[0].read_bytes())
    blob[-100] ^= 0xFF
    entries[0].write_bytes(bytes(blob))
    again = tmp_path / "again.h5"
    assert S.main(args + ["-o", str(again)]) == 0
    err = capsys.readouterr().err
    assert err.count("operator cache entry") == 1 and "checksum" in err and "rebuilt" in err
    _same_file(miss, again)
    # truncated, and a file that is no entry at all
    entries[0].write_bytes(entries[0].read_bytes()[:50])
    entries[1].write_bytes(b"garbage")
    assert S.main(args + ["-o", str(again)]) == 0
    err = capsys.readouterr().err
    assert err.count("rebuilt") == 2, err
    _same_file(miss, again)
    with monkeypatch.context() as mp:  # both rebuilt entries are good again
        mp.setattr(stress_operator.ShapeOperator, "__init__", no_build)
        assert S.main(args + ["-o", str(again)]) == 0
    # other points (a new key): a new entry, not a stale one
    assert S.main(args[:-2] + ["--grid", "7", "--operator-cache", str(cache), "-o",
                               str(tmp_path / "g7.h5")]) == 0
    assert len(list(cache.iterdir())) == 4


def test_cache_key_covers_every_option():
    from pybsem.shapes import paper_shapes
    from pybsem.stress_cache import operator_key

    base = dict(shear_modulus=2e9, poisson=0.2, plane="strain", scheme=None,
                element_length=None, disk_elements=300, points="grid", grid=41,
                line_angle=0.0, trusted_only=False, max_memory=2.0**30, load_model=None,
                mu=None, R_star=None)
    octa = paper_shapes()[3]
    keys = {operator_key(octa, base)}
    for name, value in (("shear_modulus", 3e9), ("poisson", 0.3), ("plane", "stress"),
                        ("scheme", "linear"), ("element_length", 1e-3),
                        ("disk_elements", 200), ("points", "line"), ("grid", 43),
                        ("line_angle", 10.0), ("trusted_only", True), ("max_memory", 1e6),
                        ("load_model", "point"), ("mu", 0.3), ("R_star", 1e-3)):
        keys.add(operator_key(octa, dict(base, **{name: value})))
    keys.add(operator_key(paper_shapes()[2], base))
    assert len(keys) == 16
    assert operator_key(octa, dict(base)) == operator_key(octa, base)


def test_xdmf_references_existing_datasets(tmp_path, dumps):
    out = tmp_path / "r.h5"
    assert run_cli(*dumps, "-o", out, "--grid", "9", "-q", *ALL).returncode == 0
    xdmf = tmp_path / "r.xdmf"
    root = ET.parse(xdmf).getroot()
    assert root.tag == "Xdmf"
    grids = root.findall("./Domain/Grid/Grid")
    assert len(grids) == 3  # one per dump
    n_refs = 0
    with h5py.File(out) as f:
        for dump_grid, k in zip(grids, range(3)):
            assert float(dump_grid.find("Time").get("Value")) == f.attrs["times"][k]
            shapes = dump_grid.findall("Grid")
            assert sorted(g.get("Name") for g in shapes) == sorted(f[f"dumps/{k}/stacked"])
            for g in shapes:
                n = int(g.find("Topology").get("NumberOfElements"))
                names = [a.get("Name") for a in g.findall("Attribute")]
                assert {"sigma_xx", "sigma_yy", "sigma_xy", "local_sigma_xx", "sigma_1",
                        "angle", "max_principal"} <= set(names)
                for item in g.iter("DataItem"):
                    if item.get("Format") != "HDF":
                        continue
                    fname, path = item.text.strip().split(":", 1)
                    assert (xdmf.parent / fname).exists()
                    ds = f[path]
                    dims = tuple(int(x) for x in item.get("Dimensions").split())
                    assert ds.shape == dims, path
                    assert int(item.get("Precision")) == ds.dtype.itemsize
                    assert ds.shape[0] == n
                    n_refs += 1
                for att in g.findall("Attribute"):
                    outer = att.find("DataItem")
                    assert tuple(int(x) for x in outer.get("Dimensions").split())[0] == n
    assert n_refs > 10


@pytest.mark.parametrize("layout", ["per-particle", "stacked"])
def test_read_results_reads_format1_files(tmp_path, layout):
    """Files written by format 1 (both of its layouts; kept in tests/data, made with the
    paper's load model) read into the values a format-2 run with that model computes now
    (1e-9 of each particle's largest stress)."""
    from pybsem.results import read_results

    old = read_results(os.path.join(DATA, f"results_format1_{layout}.h5"))
    D.write_dump(tmp_path / "d.dump", disk_dump(thetas=(0.7, -2.1, 0.3)))
    out = tmp_path / "new.h5"
    # the fixtures were computed with the paper's rule
    assert run_cli(tmp_path / "d.dump", "-o", out, "--grid", "6", "-q", "--precision",
                   "float64", "--load-model", "paper").returncode == 0
    new = read_results(out)
    assert list(old) == list(new) == [(0, 1), (0, 3), (0, 5)]
    for key, rec in old.items():
        assert {"sigma", "sigma_global", "principal", "angle", "points_global",
                "theta", "imbalance_relative", "shape"} <= set(rec)
        scale = np.abs(rec["sigma"]).max()
        for name, v in rec.items():
            w = new[key][name]
            if isinstance(v, str):
                assert v == w
            elif name == "angle":  # a direction: compare where the principal values differ
                pr = rec["principal"]
                ok = pr[:, 0] - pr[:, 1] > 1e-6 * scale
                assert np.allclose(np.cos(2 * v[ok]), np.cos(2 * w[ok]), atol=1e-9)
            elif np.asarray(v).dtype.kind == "f":
                tol = 1e-9 * (scale if name in ("sigma", "sigma_global", "principal") else
                              max(np.abs(v).max(), 1e-300))
                assert np.allclose(v, w, rtol=0, atol=tol), (key, name)
            else:
                assert np.array_equal(v, w), (key, name)


def test_iter_groups_and_locate(tmp_path, dumps):
    from pybsem.results import iter_groups, locate, read_results

    out = tmp_path / "r.h5"
    assert run_cli(*dumps, "-o", out, "--grid", "9", "-q").returncode == 0
    rec = read_results(out)
    with h5py.File(out) as f:
        seen = 0
        for sg in iter_groups(f):
            for j in range(0, len(sg), 5):  # rows read a few at a time
                rows = slice(j, min(j + 5, len(sg)))
                part = sg.field("sigma", rows)
                for i, pid in enumerate(sg.ids[rows].tolist()):
                    assert np.array_equal(part[i], rec[(sg.k, pid)]["sigma"])
                    g, row = locate(f, sg.k, pid)
                    assert g.name == sg.group.name and row == j + i
                    seen += 1
        assert seen == len(rec)
        with pytest.raises(KeyError):
            locate(f, 0, 2)
    assert math.isfinite(rec[(2, 1)]["imbalance_relative"])


def test_load_model_option_against_flamant(tmp_path):
    """--load-model point: each force at its contact point; a disk under diametral loads
    then has the Flamant field (closed form) inside r < 0.8 R to 5e-3 of P / (pi R), where
    the paper's element-traction rule is off by several per cent; the model is recorded."""
    from pybsem.results import read_results
    from test_stress_cli import P_LINE, R, flamant

    D.write_dump(tmp_path / "d.dump", disk_dump(thetas=(0.7,)))
    errs = {}
    for model in ("paper", "point"):
        out = tmp_path / f"{model}.h5"
        r = run_cli(tmp_path / "d.dump", "-o", out, "--grid", "25", "-q", "--load-model",
                    model, "--precision", "float64")
        assert r.returncode == 0, r.stderr
        with h5py.File(out) as f:
            assert f.attrs["load_model"] == model
        rec = read_results(out)[(0, 1)]
        rel = rec["points_global"] - rec["position"]
        inner = np.hypot(rel[:, 0], rel[:, 1]) < 0.8 * R
        ref = flamant(rel[:, 0], rel[:, 1], P_LINE, R)
        errs[model] = np.abs(rec["sigma_global"][inner] - ref[inner]).max() / (P_LINE / (math.pi * R))
    assert errs["point"] < 5e-3, errs
    assert errs["paper"] > 10 * errs["point"], errs
    r = run_cli(tmp_path / "d.dump", "-o", tmp_path / "x.h5", "--mu", "-1")
    assert r.returncode == 2 and "--mu" in r.stderr
