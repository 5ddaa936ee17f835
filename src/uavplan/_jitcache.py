"""Keep numba's on-disk cache consistent with the sources.

numba (``@njit(cache=True)``) keys a cached function on the modification time of *its
own* source file.  A kernel that calls a compiled function from another file (every
planner calls ``world.collision.segment_free``) keeps its cached machine code, with the
old callee compiled in, when only the callee's file changes: after an edit of
``collision.py`` the planners would go on answering with the old collision test while
Python-side checks use the new one.  (An upgrade rewrites every file, so installed
releases are not affected; an editable checkout is.)

So on import the package compares a fingerprint of all its sources (path, size and
modification time of every ``.py`` file) with the one recorded beside the cache, and
when they differ removes the package's cached numba code (``*.nbi`` / ``*.nbc`` under
its ``__pycache__`` directories) before any kernel is compiled or loaded.  Any source
change therefore means one full recompile, never a stale kernel.  A read-only install,
or a cache directory set with ``NUMBA_CACHE_DIR``, is left alone.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "uavplan-sources.stamp"


def fingerprint(root: Path) -> str:
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(root)}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()


def sync(root: Path | None = None) -> bool:
    """Drop the package's cached numba code if the sources changed since it was written;
    returns True when something was removed.  Never raises."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False  # the user placed the cache; they own it
    root = Path(__file__).resolve().parent if root is None else Path(root)
    try:
        fp = fingerprint(root)
        stamp = root / "__pycache__" / STAMP
        if stamp.exists() and stamp.read_text() == fp:
            return False
        removed = False
        for f in list(root.rglob("__pycache__/*.nbi")) + list(root.rglob("__pycache__/*.nbc")):
            f.unlink(missing_ok=True)
            removed = True
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(fp)
        os.replace(tmp, stamp)
        return removed
    except OSError:
        return False
