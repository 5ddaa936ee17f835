"""The numba cache guard (uavplan._jitcache): a source change anywhere in the package
drops every cached kernel, so no kernel keeps a stale copy of a function from another
file (numba only checks a function's own file)."""

from __future__ import annotations

import os
import time

from uavplan import _jitcache


def _tree(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "__pycache__").mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    return pkg


def test_unchanged_sources_keep_the_cache(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    pkg = _tree(tmp_path)
    _jitcache.sync(pkg)  # first sight: records the stamp
    kept = pkg / "sub" / "__pycache__" / "b.f-1.py311.nbi"
    kept.write_text("index")
    assert _jitcache.sync(pkg) is False
    assert kept.exists()


def test_a_changed_source_drops_every_cached_kernel(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    pkg = _tree(tmp_path)
    _jitcache.sync(pkg)
    cached = [pkg / "__pycache__" / "a.g-3.py311.nbi", pkg / "sub" / "__pycache__" / "b.f-1.py311.1.nbc"]
    for f in cached:
        f.write_text("code")
    other = pkg / "__pycache__" / "a.cpython-311.pyc"
    other.write_text("bytecode")
    time.sleep(0.01)
    (pkg / "a.py").write_text("x = 10\n")  # only the callee's file changes
    assert _jitcache.sync(pkg) is True
    assert not any(f.exists() for f in cached)
    assert other.exists()  # Python's own bytecode cache is not touched
    assert _jitcache.sync(pkg) is False  # the new stamp is recorded


def test_a_user_cache_dir_is_left_alone(tmp_path, monkeypatch):
    pkg = _tree(tmp_path)
    _jitcache.sync(pkg)
    f = pkg / "__pycache__" / "a.g-3.py311.nbi"
    f.write_text("code")
    os.utime(pkg / "a.py", ns=(1, 1))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert _jitcache.sync(pkg) is False
    assert f.exists()
