"""On-disk cache of the stress command's per-shape BEM operators (``--operator-cache``).

Building a shape's operator (the BEM set-up and the traction-to-stress operator at the
shape's evaluation points) costs about a second per shape; the cache keeps it between
runs. An entry is keyed by a hash of everything the operator depends on: the shape
(name, vertices, sphero-radius), the material (shear modulus, Poisson's ratio, plane), the
scheme, the element length or disk element count, the evaluation-point options, the
package version and the source of the BEM modules (a changed library is a new key, so an
entry of an older library is never used).

An entry file holds a magic line, the key, the SHA-256 of the payload and the payload (the
pickled operator). It is used only if the magic, the key and the digest all match and the
payload loads; anything else (a truncated, corrupted or foreign file) is reported and the
operator rebuilt and stored again. Entries are written atomically. The cache trusts its
directory as Python trusts ``__pycache__``: point it at a directory only you can write.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle

from . import __version__
from ._files import atomic_output

__all__ = ["OperatorCache", "default_cache_dir", "operator_key"]

MAGIC = b"pybsem-operator-cache 1\n"
#: the modules whose source the operators depend on (a change makes new keys)
_SOURCES = ("bem", "frames.py", "shapes.py", "stress_operator.py")


def default_cache_dir() -> str:
    """``$PYBSEM_CACHE_DIR``, else ``$XDG_CACHE_HOME/pybsem/operators``, else
    ``~/.cache/pybsem/operators``."""
    d = os.environ.get("PYBSEM_CACHE_DIR")
    if d:
        return d
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "pybsem", "operators")


def _source_digest() -> str:
    """SHA-256 over the BEM modules' source files (names and bytes)."""
    root = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256()
    for name in _SOURCES:
        p = os.path.join(root, name)
        files = ([os.path.join(p, f) for f in sorted(os.listdir(p)) if f.endswith(".py")]
                 if os.path.isdir(p) else [p] if os.path.exists(p) else [])
        for fn in files:
            h.update(os.path.relpath(fn, root).encode() + b"\0")
            with open(fn, "rb") as fh:
                h.update(fh.read())
    return h.hexdigest()


_SOURCE_DIGEST = None


def operator_key(shape, options: dict) -> str:
    """The hex key of a shape's operator under ``options`` (a JSON-able dict of the
    material, scheme, element and evaluation-point options)."""
    global _SOURCE_DIGEST
    if _SOURCE_DIGEST is None:
        _SOURCE_DIGEST = _source_digest()
    h = hashlib.sha256()
    h.update(json.dumps({"version": __version__, "source": _SOURCE_DIGEST,
                         "options": options, "name": shape.name,
                         "sphero_radius": float(shape.sphero_radius).hex(),
                         "vertices_shape": list(shape.vertices.shape)},
                        sort_keys=True).encode())
    h.update(shape.vertices.astype("<f8").tobytes())
    return h.hexdigest()


class OperatorCache:
    """A directory of operator entries ``<key>.op``."""

    def __init__(self, directory):
        self.directory = os.fspath(directory)

    def path(self, key):
        return os.path.join(self.directory, f"{key}.op")

    def load(self, key):
        """The cached object of ``key``, or ``(None, reason)`` when there is no usable entry:
        ``reason`` is None if there is no entry, else why it was rejected."""
        p = self.path(key)
        try:
            with open(p, "rb") as fh:
                blob = fh.read()
        except FileNotFoundError:
            return None, None
        except OSError as exc:
            return None, f"unreadable ({exc.strerror})"
        head = len(MAGIC)
        if not blob.startswith(MAGIC):
            return None, "not an operator cache entry"
        lines = blob[head:].split(b"\n", 2)
        if len(lines) != 3:
            return None, "truncated"
        stored_key, digest, payload = lines[0].decode("ascii", "replace"), lines[1], lines[2]
        if stored_key != key:
            return None, "its key does not match its name"
        if hashlib.sha256(payload).hexdigest().encode() != digest:
            return None, "its checksum does not match (corrupted or truncated)"
        try:
            obj = pickle.loads(payload)
        except Exception as exc:  # a payload that passed the digest but does not load
            return None, f"it does not load ({type(exc).__name__})"
        return obj, None

    def store(self, key, obj):
        """Write the entry of ``key`` atomically (errors are returned, not raised: a cache
        that cannot be written only costs the rebuild next time)."""
        payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        blob = (MAGIC + key.encode() + b"\n" + hashlib.sha256(payload).hexdigest().encode()
                + b"\n" + payload)
        try:
            os.makedirs(self.directory, exist_ok=True)
            with atomic_output(self.path(key)) as tmp:
                with open(tmp, "wb") as fh:
                    fh.write(blob)
        except OSError as exc:
            return f"{self.path(key)}: {exc.strerror or exc}"
        return None
