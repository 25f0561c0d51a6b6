"""Writing output files so that a failure leaves nothing half-written.

Every pybsem writer (shape files, contact dumps, HDF5 results, generated docs) writes to a
temporary file in the target's directory and renames it onto the target only when the
whole file is written. The temporary file is created like ``open(path, "w")`` creates a
file (mode 0666 less the umask), so the result has the permissions of any other file the
user writes (an existing file keeps its own), not the private 0600 of
:func:`tempfile.mkstemp`.
"""

import contextlib
import os
import secrets

_CREATE_ATTEMPTS = 100


def _create_beside(path: str) -> str:
    """Create a new empty file ``.<name>.<random>.tmp`` beside ``path`` and return its path.

    ``os.open`` with ``O_CREAT | O_EXCL`` and mode 0o666: the kernel applies the umask (and
    a directory's default ACL) exactly as for ``open()``, without reading or changing the
    process-wide umask; ``O_EXCL`` makes the name ours alone.
    """
    d = os.path.dirname(os.path.abspath(path))
    base = os.path.basename(path)
    for _ in range(_CREATE_ATTEMPTS):
        tmp = os.path.join(d, f".{base}.{secrets.token_hex(4)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(f"no free temporary name beside {path} after "
                          f"{_CREATE_ATTEMPTS} attempts")


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file exists (empty) and has the mode ``open(path, "w")`` would give
    (0666 less the umask, or the existing target's mode); a writer may truncate or reopen
    it. On any exception the temporary file is removed and the exception propagates, so an
    existing ``path`` is left untouched and no partial file remains.
    """
    path = os.fspath(path)
    tmp = _create_beside(path)
    try:
        with contextlib.suppress(FileNotFoundError):
            # an existing target keeps its permission bits, as open(path, "w") keeps them
            os.chmod(tmp, os.stat(path).st_mode & 0o7777)
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_output`, fsync'ed."""
    with atomic_output(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
