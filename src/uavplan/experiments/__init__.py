"""Experiments: sweeps of many planners x worlds x seeds (local pool or Dask), the
paper's tables and figures, OMPL benchmark logs, and ``uavplan reproduce``."""

from .rows import COLUMNS, TIMING_COLUMNS, read_csv
from .spec import Sweep, Task, load_sweep, planner_entry, sweep_from_dict
from .sweep import SweepOutcome, run_sweep

__all__ = ["Sweep", "Task", "SweepOutcome", "run_sweep", "load_sweep", "sweep_from_dict",
           "planner_entry", "read_csv", "COLUMNS", "TIMING_COLUMNS"]
