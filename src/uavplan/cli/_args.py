"""Argument helpers shared by the sub-commands."""

from __future__ import annotations

import os
from pathlib import Path

from ..checks import vec3
from ..errors import InputError


def point3(text: str, what: str = "point"):
    """Parse 'X,Y,Z' into three finite floats (a list)."""
    return vec3(str(text), what).tolist()


def parse_value(text: str):
    """A planner option value from the command line: bool, int, float or string."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def options(pairs) -> dict:
    """``-o name=value`` pairs -> dict."""
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise InputError(f"option must be NAME=VALUE, got {pair!r}")
        k, v = pair.split("=", 1)
        out[k.strip().replace("-", "_")] = parse_value(v.strip())
    return out


#: the file names of the outputs of one format: a page written into ``x.png`` or a world into
#: ``x.txt`` was accepted without a word (the user's viewer then fails on it)
JSON, HTML, PNG, CSV = (".json",), (".html", ".htm"), (".png",), (".csv",)


def check_out_path(path, suffixes=(), what: str = "--out", kind: str = "") -> Path:
    """An output path whose folder exists and that is a regular file or a new path (so
    failures happen before any work); with ``suffixes``, its name must end in one of them
    (any case): ``kind`` says what is written."""
    from .._io import output_target

    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{what} {p}: {kind or 'the output'} is written as {' or '.join(suffixes)}, "
                         f"not {p.suffix or 'a name without a suffix'}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{p}: folder {parent} does not exist")
    output_target(p)  # refuses directories, devices, FIFOs, sockets
    return p


def _file_key(path):
    """What identifies the file a path names: (device, inode) when it exists (so hard links,
    symlinks and every spelling agree), else its absolute path with symlinks resolved."""
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", os.path.normcase(os.path.realpath(path)))


def check_distinct_files(outputs, inputs=()) -> None:
    """Refuse an output that is one of the command's inputs or another of its outputs
    (the same file under any name: a symlink, a hard link, ``./x`` for ``x``).
    ``outputs`` and ``inputs`` are sequences of (what, path) pairs; None paths are skipped."""
    seen = {}
    for what, path in inputs:
        if path is not None:
            seen.setdefault(_file_key(path), ("input", what, path))
    for what, path in outputs:
        if path is None:
            continue
        key = _file_key(path)
        if key in seen:
            role, other, other_path = seen[key]
            same = f"{other} {other_path}" if str(other_path) != str(path) else other
            raise InputError(f"{what} {path} is the same file as the {role} {same}; "
                             f"refusing to overwrite it")
        seen[key] = ("output", what, path)


def named_worlds(results, world_flag=None) -> list:
    """(what, path) of the world files the result files name (read when no --world is
    given: then they are inputs too).  Unreadable results are left to the command to report."""
    import json

    if world_flag is not None:
        return []
    out = []
    for r in results:
        try:
            with open(r, encoding="utf-8") as f:
                w = json.load(f).get("world")
        except (OSError, ValueError, AttributeError, RecursionError):
            continue
        if isinstance(w, str):
            p = Path(w)
            if not p.exists() and not p.is_absolute():
                p = Path(r).resolve().parent / w  # as the viewer resolves it
            out.append((f"world named in {r}", p))
    return out


def load_world_arg(path, seed: int = 0):
    """--world FILE, or the paper city of ``seed`` when no file is given."""
    from ..world import load_world, paper_city

    if path is None:
        return paper_city(seed), None
    return load_world(path), str(path)
