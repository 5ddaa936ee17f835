"""Running one task and turning its outcome into a row; used by every backend.

Nothing a run does may stop the sweep: an exception becomes a row with status
``error`` and the reason (exception type and message, one line).
"""

from __future__ import annotations

import os
import socket
import time
from collections import OrderedDict

from ..metrics import METRIC_KEYS
from .spec import Task, canonical_json

_WORLD_CACHE: OrderedDict = OrderedDict()
_WORLD_CACHE_SIZE = 4  # the tasks of one world come one after the other (run-major order)


def _world(ref):
    key = (ref.kind, ref.seed, ref.path, ref.options, ref.start, ref.goal)
    w = _WORLD_CACHE.get(key)
    if w is None:
        w = ref.build()
        _WORLD_CACHE[key] = w
        while len(_WORLD_CACHE) > _WORLD_CACHE_SIZE:
            _WORLD_CACHE.popitem(last=False)
    else:
        _WORLD_CACHE.move_to_end(key)
    return w


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def base_row(task: Task) -> dict:
    """The identity and description of a run, before it runs."""
    p, w = task.planner, task.world
    row = {
        "run": task.index, "planner": p.label, "method": p.method, "params_hash": p.params_hash,
        "world": w.world_id, "city_seed": w.seed, "seed": task.seed,
        "params": canonical_json(p.params), "world_spec": canonical_json(w.to_dict()),
        "start": None, "goal": None, "status": None, "message": "", "error": "",
        "jit_time_s": None, "wall_s": None, "worker": worker_name(),
    }
    row.update({k: None for k in METRIC_KEYS})
    row["success"] = False
    return row


def failed_row(task: Task, status: str, reason: str, wall_s: float | None = None) -> dict:
    row = base_row(task)
    row.update(status=status, message=reason, error=reason, wall_s=wall_s)
    return row


def run_task(task: Task) -> dict:
    """Plan one run; never raises (a failure is a row)."""
    from ..api import plan

    t0 = time.perf_counter()
    row = base_row(task)
    try:
        world = _world(task.world)
        res = plan(world, method=task.planner.method, seed=task.seed, **task.planner.options)
    except Exception as e:  # noqa: BLE001 - any failure of one run is recorded, the sweep goes on
        msg = " ".join(f"{type(e).__name__}: {e}".split())
        row.update(status="error", message=msg, error=msg, wall_s=time.perf_counter() - t0)
        return row
    row.update(res.metrics)
    row.update(
        status="ok" if res.success else "no_path", message=res.message,
        start=canonical_json(res.start.tolist()), goal=canonical_json(res.goal.tolist()),
        jit_time_s=float(res.extra.get("jit_time_s", 0.0)), wall_s=time.perf_counter() - t0,
    )
    return row
