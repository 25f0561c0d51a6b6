"""pybsem._direct_io: the aligned split of a write, and files written with O_DIRECT equal,
byte for byte, the same writes through the page cache; a write failing in the stress
command's background writer fails the run with no output file."""
import os
import sys

import numpy as np
import pytest

from pybsem import _direct_io as dio

sys.path.insert(0, os.path.dirname(__file__))


def test_split_aligned_covers_the_write_with_an_aligned_middle():
    rng = np.random.default_rng(3)
    cases = [(0, 0), (0, 4096), (1, 4095), (1, 4096), (4095, 2), (4096, 8192), (10, 10)]
    cases += [(int(o), int(n)) for o, n in zip(rng.integers(0, 10**7, 500),
                                                rng.integers(0, 3 * 10**5, 500))]
    for off, n in cases:
        h, m, t = dio.split_aligned(off, n)
        assert h + m + t == n and min(h, m, t) >= 0
        assert m % dio.ALIGN == 0
        if m:
            assert (off + h) % dio.ALIGN == 0 and h < dio.ALIGN and t < dio.ALIGN
        else:  # no whole block inside the write
            assert (off // dio.ALIGN + 1) * dio.ALIGN + dio.ALIGN > off + n or n < dio.ALIGN


def _random_ranges(rng, size, count):
    """Disjoint ranges covering [0, size) in random order, of random lengths (some far
    above MIN_DIRECT, some of a few bytes)."""
    cuts = np.unique(np.concatenate([[0, size], rng.integers(1, size, count - 1)]))
    ranges = list(zip(cuts[:-1].tolist(), np.diff(cuts).tolist()))
    rng.shuffle(ranges)
    return ranges


def _write_all(path, ranges, data, direct):
    with open(path, "wb") as f:
        f.truncate(data.size)
    w = dio.RangeWriter(path, direct=direct)
    for off, n in ranges:
        w.pwrite(memoryview(data[off:off + n]), off)
    state = (w.direct, w.direct_bytes)
    w.close()
    return np.fromfile(path, np.uint8), state


def test_direct_writes_equal_page_cache_writes(tmp_path):
    """The same disjoint writes (random offsets and lengths, random order) with and without
    O_DIRECT give the expected bytes; with it, exactly the aligned middles of at least
    MIN_DIRECT bytes went directly (where the file system takes O_DIRECT)."""
    rng = np.random.default_rng(11)
    size = 3 * 2**20 + 777
    expected = rng.integers(0, 256, size, dtype=np.uint8)
    ranges = _random_ranges(rng, size, 40) + [(0, 0)]
    got, (used, nbytes) = _write_all(tmp_path / "direct.bin", ranges, expected, True)
    assert np.array_equal(got, expected)
    got, (used_off, nbytes_off) = _write_all(tmp_path / "cache.bin", ranges, expected, False)
    assert np.array_equal(got, expected) and not used_off and nbytes_off == 0
    if not used:
        pytest.skip(f"{tmp_path}: the file system refuses O_DIRECT (page cache only: checked)")
    middles = [dio.split_aligned(off, n)[1] for off, n in ranges]
    assert nbytes == sum(m for m in middles if m >= dio.MIN_DIRECT) > size / 2


def test_refused_direct_write_falls_back_to_the_page_cache(tmp_path, monkeypatch):
    """A file system that opens with O_DIRECT but refuses the write (EINVAL) gets every
    byte through the page cache, the refused range included."""
    import errno

    real = os.pwrite
    refused = {"n": 0}
    direct_fds = set()
    real_open = os.open

    def opening(path, flags, *a):
        fd = real_open(path, flags, *a)
        if flags & getattr(os, "O_DIRECT", 0):
            direct_fds.add(fd)
        return fd

    def pwrite(fd, data, off):
        if fd in direct_fds:
            refused["n"] += 1
            raise OSError(errno.EINVAL, "Invalid argument")
        return real(fd, data, off)

    if not hasattr(os, "O_DIRECT"):
        pytest.skip("no O_DIRECT on this platform")
    monkeypatch.setattr(os, "open", opening)
    monkeypatch.setattr(os, "pwrite", pwrite)
    rng = np.random.default_rng(5)
    size = 2**20 + 5
    expected = rng.integers(0, 256, size, dtype=np.uint8)
    got, (used, nbytes) = _write_all(tmp_path / "f.bin", _random_ranges(rng, size, 4),
                                     expected, True)
    assert np.array_equal(got, expected)
    if direct_fds:   # opened with O_DIRECT: refused once, then the page cache only
        assert refused["n"] == 1 and not used and nbytes == 0


def test_failed_background_write_fails_the_run(tmp_path, monkeypatch):
    """A write error in the row writer's thread (here: ENOSPC on the third batch) ends the
    stress command with an error naming it, and leaves no file at the output path."""
    import errno

    from test_stress_cli import octagon_pack_dump

    from pybsem import dump as D
    from pybsem import results_stream as RS
    from pybsem import stress as S

    monkeypatch.setenv("PYBSEM_CACHE_DIR", str(tmp_path / "operators"))
    dump = tmp_path / "pack.dump"
    D.write_dump(dump, octagon_pack_dump())
    calls = {"n": 0}
    real = RS.RowWriter.write

    def failing(self, ds, row0, data):
        calls["n"] += 1
        if calls["n"] > 30:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, ds, row0, data)

    monkeypatch.setattr(RS.RowWriter, "write", failing)
    monkeypatch.setattr(S, "BATCH_MAX", 1)
    out = tmp_path / "r.h5"
    code = S.main([str(dump), "-o", str(out), "--quiet", "--grid", "9"])
    assert code != 0 and calls["n"] > 30
    assert not out.exists() and not out.with_suffix(".xdmf").exists()
