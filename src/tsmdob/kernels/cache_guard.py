"""Keep numba's on-disk cache in step with the kernel sources.

numba checks a cached function only against the file it is defined in. The engine
inlines helpers from other kernel modules (drives, chain, friction, ...), so after
editing one of those its cached engine would still run the old code. At import, a
digest of all kernel sources is compared with the one stored beside numba's cache
files (``kernels/__pycache__``); if they differ, the cached kernels are deleted and
recompiled on first use. (With ``NUMBA_CACHE_DIR`` set, numba keeps its cache
elsewhere and this guard does nothing; clear that folder after editing kernels.)
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "tsmdob-kernel-sources.sha1"


def sources_digest(folder: Path) -> str:
    """SHA-1 hex digest of the names and contents of every ``*.py`` file in ``folder``."""
    h = hashlib.sha1()
    for path in sorted(folder.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def invalidate_stale_cache(folder: Path | None = None) -> bool:
    """Delete the kernels' numba cache files if the sources changed since they were
    written; returns True if it did. Never raises for an unwritable folder."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    folder = Path(__file__).parent if folder is None else Path(folder)
    cache = folder / "__pycache__"
    digest = sources_digest(folder)
    stamp = cache / STAMP
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
        return True
    except OSError:
        return False


def engine_cache_is_warm(folder: Path | None = None) -> bool | None:
    """Whether numba's on-disk cache holds the engine (:mod:`.trapezoid`'s index files), so
    that a first run loads it in about a second instead of compiling it (about a minute on
    two cores). None when ``NUMBA_CACHE_DIR`` moves the cache elsewhere (not looked for)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    folder = Path(__file__).parent if folder is None else Path(folder)
    return any((folder / "__pycache__").glob("trapezoid.*.nbi"))
