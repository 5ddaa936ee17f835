"""``uavplan`` command line: a thin shell over the library.

Each sub-command lives in ``uavplan/cli/commands/<name>.py`` with a
``register(subparsers)`` function that adds its parser and sets ``func`` (called with
the parsed arguments, returning the exit code).  Commands are found automatically.

Exit codes: 0 done, 1 no path found within the limits, 2 bad input or usage.  Errors are
one line on stderr, ``uavplan: error: ...``, never a traceback (set UAVPLAN_DEBUG=1 to
see one).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import re
import sys

from ..errors import InputError, PlanningLimitError

EXIT_OK, EXIT_NO_PATH, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes "-5,3,2" and "-1e3" for options (only "-5" and "-.5" look like numbers
        # to it), so `--start -5,3,2` failed ("expected one argument"): a dash and a digit is
        # a value here (no option of ours is spelt so)
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message):  # one line, exit 2 (argparse's own default prints usage)
        # a command's parser names its command ("uavplan plan: ..."); the top one's name is the prefix already
        raise SystemExit(_fail(message if self.prog == "uavplan" else f"{self.prog}: {message}"))


def _fail(msg: str) -> int:
    msg = " ".join(str(msg).split())
    print(f"uavplan: error: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def build_parser() -> argparse.ArgumentParser:
    from . import commands

    p = _Parser(prog="uavplan", description="3D UAV path planning in cities (dRRT, RRT, A*, ACO, ...)")
    from .._version import __version__

    p.add_argument("--version", action="version", version=f"uavplan {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not mod.name.startswith("_"):
            importlib.import_module(f"{commands.__name__}.{mod.name}").register(sub)
    return p


#: the output options of the commands (an empty value names no file)
_OUTPUTS = ("out", "png", "html")


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        for name in _OUTPUTS:  # an empty file name was taken for "not given": nothing written, exit 0
            if getattr(args, name, None) == "":
                raise InputError(f"--{name}: the file name is empty")
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return EXIT_BAD_INPUT
        return int(args.func(args) or 0)
    except SystemExit as e:  # argparse: --help (0) or our one-line error (2)
        return int(e.code or 0) if not isinstance(e.code, str) else _fail(e.code)
    except (InputError, PlanningLimitError) as e:
        return _fail(e)
    except json.JSONDecodeError as e:
        return _fail(f"malformed JSON: {e}")
    except BrokenPipeError:  # e.g. `uavplan planners | head`: not an error (before OSError, its base)
        _quiet_stdout()
        return EXIT_OK
    except FileNotFoundError as e:
        return _fail(f"{e.filename}: no such file")
    except OSError as e:
        return _fail(f"{getattr(e, 'filename', '') or ''}: {e.strerror or e}")
    except KeyboardInterrupt:
        return _fail("interrupted")
    except Exception as e:  # a bug: still one line, unless debugging
        if os.environ.get("UAVPLAN_DEBUG"):
            raise
        return _fail(f"internal error ({type(e).__name__}: {e}); rerun with UAVPLAN_DEBUG=1 for details")


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush of a closed pipe
    raises nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def run() -> None:
    code = main()
    try:
        sys.stdout.flush()  # a reader that went away (`| head`) is not an error
    except BrokenPipeError:
        _quiet_stdout()
    sys.exit(code)
