"""``drrt_plus``: the dRRT search (paper defaults, :mod:`.drrt`) followed by the
post-processor (:mod:`uavplan.postprocess`: shortcutting and turn-limited filleting),
which the front door runs by default for every non-paper planner.  The project's
recommended planner: dRRT finds a path in a fraction of a millisecond, and the
post-processor turns its zig-zag into a short curve with no turn over ``max_turn_deg``.
"""

from __future__ import annotations

from . import register
from .base import PlannerSpec
from .drrt import PARAMS, solve, validate, warmup

register(PlannerSpec("drrt_plus", solve, PARAMS,
                     "dRRT search + post-processing (shortcuts, turn-limited fillets): recommended",
                     paper=False, warmup=warmup, validate=validate))
