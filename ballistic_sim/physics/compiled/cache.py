"""numba's on-disk cache keyed to every source the compiled engine is made of, not to one file each.

numba checks a cached function against a hash of the one file that defines it, but its machine code
also holds the helpers inlined from other files (``inline="always"`` kernels, the flight-model and
ground overloads, constants such as the contact tolerance): after an edit or an upgrade of one of
those, that check passes and stale code runs. So every compiled function of this package is stamped
with one hash over all of ``SOURCES`` instead: a change to any of them recompiles everything, once
(~20 s), and a cache written by other sources is never loaded. numba's own choice of cache folder is
kept (``NUMBA_CACHE_DIR`` if set, else ``__pycache__`` beside the sources, else the user's cache).

Imported by ``compiled/__init__.py`` before any compiled function is defined.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba.core import caching

PACKAGE = Path(__file__).resolve().parent
PHYSICS = PACKAGE.parent
_FOLDER = os.path.dirname(os.path.abspath(__file__))  # as the import system names this package's files
# the compiled engine, and what its machine code takes from outside it: the contact tolerance
# (collide), the stale-event rule (versions), the field layouts of the model objects it is compiled
# for (flight/, ground), the drag kernels (air/) and the DEM's landing kernel and labels
# (terrain/landing, terrain/ground) and the drag flights' landing on it (terrain/flight_landing)
TERRAIN = PHYSICS.parent / "terrain"
SOURCES = (sorted(PACKAGE.glob("*.py")) + [PHYSICS / "collide.py", PHYSICS / "versions.py", PHYSICS / "ground.py"]
           + sorted((PHYSICS / "flight").glob("*.py")) + sorted((PHYSICS / "air").glob("*.py"))
           + [TERRAIN / "landing.py", TERRAIN / "ground.py", TERRAIN / "flight_landing.py"])


def sources_hash(paths=SOURCES) -> str:
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


STAMP = sources_hash()


class _Stamped:
    """A numba cache locator for this package's functions only, stamped with ``STAMP``."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if os.path.dirname(os.path.abspath(py_file)) != _FOLDER:
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return STAMP


LOCATORS = tuple(type(f"Stamped{base.__name__}", (_Stamped, base), {})
                 for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                              caching.UserWideCacheLocator))


def install() -> None:
    """Put the stamped locators first in numba's list (once per process)."""
    classes = caching.CacheImpl._locator_classes
    if not any(isinstance(c, type) and issubclass(c, _Stamped) for c in classes):
        classes[:0] = LOCATORS


install()
