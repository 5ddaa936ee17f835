"""Small file helpers: outputs are written atomically so that a failure never leaves a
half-written file behind, and only ever replace a regular file (or create a new one)."""

from __future__ import annotations

import json
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import InputError, file_error

#: temporary files are named ``.<name>.<pid>.<random><suffix>`` beside their output, so a
#: temp left by a killed process (kill -9 runs no clean-up) is recognised and removed by the
#: next write of the same output
_TMP_SEP = "."


def output_target(path) -> Path:
    """The file an output written to ``path`` really replaces: ``path`` itself, or the
    regular file a symlink at ``path`` points to (the link is kept).  A directory, device,
    FIFO or socket there is refused: writing "atomically" would replace it with a file."""
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return target
    except OSError as e:
        raise file_error(path, f"cannot be written ({e.strerror or e})") from None
    if stat.S_ISDIR(st.st_mode):
        raise file_error(path, "is a directory")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a character device" if stat.S_ISCHR(st.st_mode) else "a block device" if stat.S_ISBLK(st.st_mode)
                else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "not a regular file")
        raise file_error(path, f"is {kind}; outputs are written to regular files or new paths only")
    return target


def _remove_stale_temps(parent: Path, name: str) -> None:
    """Remove temps of ``name`` left by processes that no longer exist."""
    prefix = "." + name + _TMP_SEP
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return
    for e in entries:
        if not e.name.startswith(prefix):
            continue
        pid_text = e.name[len(prefix):].split(_TMP_SEP, 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or _alive(int(pid_text)):
            continue
        try:
            if e.is_file(follow_symlinks=False):
                os.unlink(e.path)
        except OSError:
            pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # exists (another user's) or cannot tell: keep its file
    return True


@contextmanager
def atomic_output(path, suffix: str = ".tmp", lazy: bool = False):
    """Yield a temporary path beside ``path``; on success it replaces ``path`` (or, when
    ``path`` is a symlink to a regular file, the file it points to), on any failure it is
    removed.  (``suffix`` lets writers that pick a format from the file name, like
    matplotlib's, see the right one.)  ``lazy``: the temporary file is not created here but
    by the writer, so a long computation before the writer opens it (an animation being
    rendered) leaves nothing behind when the process is killed."""
    target = output_target(path)
    parent = target.parent if str(target.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temps(parent, target.name)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}{_TMP_SEP}{os.getpid()}{_TMP_SEP}", suffix=suffix,
                               dir=parent)
    os.close(fd)
    if lazy:
        os.unlink(tmp)
    try:
        yield tmp
        try:  # a replaced file keeps its mode; a new one gets the usual mode of a new file
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except OSError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)  # mkstemp makes the file private (0600)
        output_target(target)  # refuse a special file that appeared meanwhile
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path, obj, indent=None) -> None:
    atomic_write_text(path, json.dumps(obj, indent=indent, allow_nan=False) + "\n")


#: the format name of a planned result's JSON file (written by ``PlanResult.save``)
RESULT_FORMAT = "uavplan.result/1"


def read_result_file(path) -> dict:
    """A ``uavplan.result/1`` file as its JSON object (format checked), with the file's
    name in ``"_where"``; the one reader behind ``fly``, ``export`` and ``view``."""
    from .errors import InputError

    d = read_json(path)
    if not isinstance(d, dict) or d.get("format") != RESULT_FORMAT:
        raise file_error(path, f"not a {RESULT_FORMAT} file (its 'format' is "
                         f"{d.get('format') if isinstance(d, dict) else None!r})")
    # the fields the readers look into, by type: a hand-edited file gets one line naming
    # the field, not an internal error where it is first used
    for key, kind, what in (("params", dict, "an object"), ("extra", dict, "an object"),
                            ("metrics", dict, "an object"), ("world_fingerprint", str, "a string"),
                            ("message", str, "a string")):
        v = d.get(key)
        if v is not None and not isinstance(v, kind):
            raise file_error(path, f"'{key}' must be {what}, got {type(v).__name__}")
    params = d.get("params") or {}
    for key, kind, what in (("geozones", dict, "an object"), ("no_fly", list, "a list")):
        v = params.get(key)
        if v is not None and not isinstance(v, kind):
            raise file_error(path, f"'params.{key}' must be {what}, got {type(v).__name__}")
    mission = (d.get("extra") or {}).get("mission")
    if mission is not None and not isinstance(mission, dict):
        raise file_error(path, f"'extra.mission' must be an object, got {type(mission).__name__}")
    d["_where"] = str(path)
    return d


def read_json(path, *, object_required: bool = False):
    """A JSON input file, with one-line errors (InputError) that name the file and what is
    wrong: missing, a directory, not UTF-8, malformed (line and column), nested too deeply,
    or (``object_required``) not a JSON object."""
    from .errors import InputError

    path = Path(path)
    if not path.exists():
        raise file_error(path, "no such file")
    if path.is_dir():
        raise file_error(path, "is a directory")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise file_error(path, "not a UTF-8 text file") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise file_error(path, f"malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise file_error(path, "JSON nested too deeply") from None
    if object_required and not isinstance(d, dict):
        raise file_error(path, "the file must hold a JSON object")
    return d
