"""Large writes that bypass the page cache (``O_DIRECT``), for the stress command's rows.

Writing gigabytes through the page cache costs the kernel's copy and page handling as
system time on the writing core, and the dirty pages are written back later by kernel
threads that compete with the ranks. ``O_DIRECT`` moves the bytes from the process's buffer
to the device. Measured on the project's 2-core VM by ``bench/direct_io.py`` (2026-12-18):
2.5 GB in 3.0-3.3 s of wall time and 0.3 s of system time, against 5.9-7.1 s and 5.6-7.0 s
of system time through the page cache.

``O_DIRECT`` needs the file offset, the length and the buffer's address aligned to the
device's block; ``ALIGN`` = 4096 bytes covers the usual 512 and 4096. :func:`split_aligned`
cuts a write into an unaligned head and tail, written through the page cache, and an aligned
middle, copied into a page-aligned buffer and written directly. No block is written both
ways: a block is written directly only when it lies wholly inside one write, and the writes
into a file never overlap, so the page cache and the device never hold two versions of a
block. Where the file system refuses ``O_DIRECT`` (tmpfs, some network file systems:
``EINVAL``), or the platform has none, every byte goes through the page cache.
"""

from __future__ import annotations

import errno
import mmap
import os

__all__ = ["ALIGN", "MIN_DIRECT", "split_aligned", "RangeWriter"]

ALIGN = 4096
#: aligned middles shorter than this go through the page cache too (not worth a syscall)
MIN_DIRECT = 64 * 1024


def split_aligned(offset, n, align=ALIGN):
    """``(head, middle, tail)`` byte counts of a write of ``n`` bytes at file ``offset``:
    the head up to the first multiple of ``align``, the middle whole blocks, the tail the
    rest; ``head + middle + tail == n``, ``(offset + head) % align == 0``,
    ``middle % align == 0``."""
    head = -offset % align
    if head >= n:
        return n, 0, 0
    middle = (n - head) // align * align
    return head, middle, n - head - middle


def _pwrite_all(fd, data, offset):
    done = 0
    while done < len(data):
        done += os.pwrite(fd, data[done:], offset + done)


class RangeWriter:
    """Writes byte ranges of one existing file, the aligned middle of each with
    ``O_DIRECT`` when ``direct`` is true and the file system takes it."""

    def __init__(self, path, direct=True):
        self.fd = os.open(path, os.O_WRONLY)
        self.dfd = None
        if direct and hasattr(os, "O_DIRECT"):
            try:
                self.dfd = os.open(path, os.O_WRONLY | os.O_DIRECT)
            except OSError:
                self.dfd = None
        self._bounce = None
        self.direct_bytes = 0      # bytes written with O_DIRECT (for tests and reports)

    @property
    def direct(self):
        return self.dfd is not None

    def pwrite(self, data, offset):
        """Write the bytes ``data`` (a byte memoryview) at file ``offset``."""
        n = len(data)
        head, middle, tail = split_aligned(offset, n) if self.dfd is not None else (n, 0, 0)
        if middle < MIN_DIRECT:
            head, middle, tail = n, 0, 0
        if head:
            _pwrite_all(self.fd, data[:head], offset)
        if middle:
            self._write_direct(data[head:head + middle], offset + head)
        if tail:
            _pwrite_all(self.fd, data[head + middle:], offset + head + middle)

    def _write_direct(self, data, offset):
        n = len(data)
        if self._bounce is None or len(self._bounce) < n:
            if self._bounce is not None:
                self._bounce.close()
            self._bounce = mmap.mmap(-1, n)          # anonymous: page-aligned
        view = memoryview(self._bounce)[:n]
        view[:] = data
        try:
            _pwrite_all(self.dfd, view, offset)
            self.direct_bytes += n
        except OSError as exc:
            if exc.errno != errno.EINVAL:
                raise
            os.close(self.dfd)   # refused here (a partial direct write is rewritten whole)
            self.dfd = None
            _pwrite_all(self.fd, data, offset)
        finally:
            view.release()

    def close(self):
        for fd in (self.fd, self.dfd):
            if fd is not None:
                os.close(fd)
        self.fd = self.dfd = None
        if self._bounce is not None:
            self._bounce.close()
            self._bounce = None
