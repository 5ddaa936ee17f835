"""dRRT's greedy search with a stall bound, for ``drrt_plus``'s first phase.

The search is the paper's loop itself (:func:`.drrt.drrt_search`, which the paper-faithful
``drrt`` runs without the bound), drawing the same random numbers in the same order,
plus one counter: extensions attempted since the tree last came closer to the goal.
When it reaches ``stall_extensions`` the search gives up with ``STALLED``: behind a long
wall or in a courtyard the goal bias (P_target = 0.9) keeps pulling the tree against the
same obstacle, and dRRT would add thousands of detour nodes there before it finds the
gap.  Until a stall, the search is dRRT's, node for node (tested on the paper cities).
"""

from __future__ import annotations

import numpy as np

from ._tree import TreeStatus
from .drrt import DrrtSettings, drrt_search

STALLED = TreeStatus.STALLED


def greedy_settings(params: dict, max_nodes: int, scale: float = 1.0) -> tuple:
    """dRRT's settings (a plain DrrtSettings tuple) from drrt_plus's checked ``params``:
    StepSize and StepSize_max times ``scale``, at most ``max_nodes`` nodes, no clock (the
    overall time limit is drrt_plus's: this phase is bounded by the stall test)."""
    cfg = DrrtSettings.from_params(params, max_nodes)
    if scale != 1.0:
        cfg = cfg._replace(step=scale * cfg.step, step_max=scale * cfg.step_max)
    return tuple(cfg)[:-1] + (np.inf,)  # time_limit_s, the last field (NamedTuple._replace costs 2 us)


def greedy_search(cm, start, goal, cfg: tuple, params: dict, seed: int):
    """dRRT from ``start`` to ``goal`` with the settings ``cfg`` (:func:`greedy_settings`)
    and the stall bound of ``params`` (``stall_extensions``, ``stall_progress``); returns
    drrt_kernel's tuple (status STALLED on a stall)."""
    return drrt_search(cm, start, goal, cfg, seed, int(params["stall_extensions"]),
                       float(params["stall_progress"]))
