"""The same sweep on a real Dask LocalCluster gives the same rows as the local pool."""

import time

import pytest

from uavplan import planners
from uavplan.experiments import TIMING_COLUMNS, run_sweep, sweep_from_dict
from uavplan.experiments.dask_backend import run_task_isolated
from uavplan.planners.base import Param, PlannerSpec

distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed "
                                                        "(pip install 'uavplan[dask]')")


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_local_cluster_matches_local_pool(tmp_path):
    sw = sweep_from_dict({"planner": ["rrt", "drrt", {"name": "drrt", "label": "drrt_p5",
                                                       "options": {"p_target": 0.5}}],
                          "seeds": "0-1", "world": [{"kind": "paper_city", "seeds": [0, 4]}]})
    local = run_sweep(sw, tmp_path / "local.csv", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = run_sweep(sw, tmp_path / "dask.csv", scheduler=cluster.scheduler_address, progress=False)
    assert len(local.rows) == len(dask.rows) == 12
    assert all(r["status"] == "ok" for r in dask.rows)
    assert _strip(local.rows) == _strip(dask.rows)
    # the rows really came from other processes
    assert {r["worker"] for r in dask.rows}.isdisjoint({r["worker"] for r in local.rows})


def _sleepy(problem, params, seed):
    time.sleep(params["sleep_s"])
    return planners.get("drrt").solve(problem, {**planners.get("drrt").defaults()}, seed)


def test_isolated_run_is_killed_at_the_timeout():
    spec = PlannerSpec("test_sleepy", _sleepy, [Param("sleep_s", 0.0, float, 0.0)], "test planner",
                       warmup=planners.get("drrt").warmup)
    planners.register(spec)
    try:
        sw = sweep_from_dict({"planner": [{"name": "test_sleepy", "options": {"sleep_s": 30.0}},
                                          {"name": "test_sleepy", "label": "quick"}]})
        slow, quick = sw.tasks()
        t0 = time.perf_counter()
        row = run_task_isolated(slow, 1.0)
        assert time.perf_counter() - t0 < 15
        assert row["status"] == "timeout" and "timeout of 1 s" in row["error"]
        row = run_task_isolated(quick, 30.0)
        assert row["status"] == "ok" and row["length_m"] > 0
    finally:
        planners._REGISTRY.pop("test_sleepy", None)
