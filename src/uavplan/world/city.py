"""The paper's random city (Section "Modeling of urban buildings"), made reproducible.

The paper fixes the space (500 m cube), the building heights (uniform 18-270 m) and the
task (start (10, 10, 1), goal (470, 420, 50)) but not how many buildings there are or
how big they are.  Our choice, documented in ``docs/city.md``:

* the ground is cut into square lots of ``lot_m`` = 50 m (a 10 x 10 block grid);
* each lot holds one building with probability ``fill`` = 0.55;
* a footprint is a rectangle with sides uniform in [20, 40] m placed uniformly inside
  its lot but at least ``street_m / 2`` = 5 m from the lot edge, so streets are >= 10 m
  wide and the city stays passable at low altitude;
* heights are uniform in [18, 270] m;
* no footprint comes within ``keep_clear_m`` = 10 m (horizontally) of the start or the
  goal, so both are free and can be left in every direction.

About 55 buildings per city, covering ~25 % of the ground.  The straight start-goal line
is blocked in most seeds (the fraction is measured by ``benchmarks/city_stats.py``).
"""

from __future__ import annotations


import numpy as np

from ..checks import check_seed, is_finite_number, vec3
from ..errors import InputError
from .model import Box, World

PAPER_START = (10.0, 10.0, 1.0)
PAPER_GOAL = (470.0, 420.0, 50.0)
PAPER_SIZE = (500.0, 500.0, 500.0)


def _xy_dist_to_rect(p, x0, y0, x1, y1) -> float:
    dx = max(x0 - p[0], 0.0, p[0] - x1)
    dy = max(y0 - p[1], 0.0, p[1] - y1)
    return float(np.hypot(dx, dy))


#: lots a random city may have (a 25 km square of 50 m lots: 250,000 lots, ~140,000 buildings)
MAX_LOTS = 250_000


def _number(v, name) -> float:
    if not is_finite_number(v):
        raise InputError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def random_city(
    seed: int = 0,
    size=PAPER_SIZE,
    start=PAPER_START,
    goal=PAPER_GOAL,
    lot_m: float = 50.0,
    fill: float = 0.55,
    side_m=(20.0, 40.0),
    height_m=(18.0, 270.0),
    street_m: float = 10.0,
    keep_clear_m: float = 10.0,
) -> World:
    """A seeded random city of box buildings on a lot grid (see the module docstring)."""
    rng = np.random.default_rng(check_seed(seed))
    sx, sy, sz = (float(v) for v in vec3(size, "size"))
    lot_m, fill, street_m = (_number(v, name) for v, name in ((lot_m, "lot_m"), (fill, "fill"),
                                                                 (street_m, "street_m")))
    if not (sx > 0 and sy > 0 and sz > 0):
        raise InputError(f"size must be three positive numbers of metres, got {[sx, sy, sz]}")
    if not (lot_m > 0 and 0 <= street_m < lot_m):
        raise InputError(f"lot_m must be positive and street_m in [0, lot_m), got {lot_m}, {street_m}")
    if not 0.0 <= fill <= 1.0:
        raise InputError(f"fill must be a share in [0, 1], got {fill}")
    nx, ny = int(sx // lot_m), int(sy // lot_m)
    if nx * ny > MAX_LOTS:  # each lot draws its numbers in Python: a 1e9 m city never ends
        raise InputError(f"a random city of {nx} x {ny} lots is more than {MAX_LOTS:,} lots: make it "
                         "smaller or its lots larger")
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    boxes = []
    for i in range(nx):
        for j in range(ny):
            # draw every random number for the lot first, so a skipped lot does not shift
            # the stream of the lots after it
            build = rng.random() < fill
            w = rng.uniform(*side_m)
            d = rng.uniform(*side_m)
            u = rng.random()
            v = rng.random()
            h = rng.uniform(*height_m)
            if not build:
                continue
            inner = lot_m - street_m
            w = min(w, inner)
            d = min(d, inner)
            x0 = i * lot_m + street_m / 2 + u * (inner - w)
            y0 = j * lot_m + street_m / 2 + v * (inner - d)
            x1, y1 = x0 + w, y0 + d
            h = min(h, sz)
            if (_xy_dist_to_rect(start, x0, y0, x1, y1) < keep_clear_m
                    or _xy_dist_to_rect(goal, x0, y0, x1, y1) < keep_clear_m):
                continue
            boxes.append(Box((x0, y0, 0.0), (x1, y1, h)))
    meta = {
        "generator": "uavplan.random_city", "seed": int(seed), "lot_m": lot_m, "fill": fill,
        "side_m": list(side_m), "height_m": list(height_m), "street_m": street_m,
        "keep_clear_m": keep_clear_m,
    }
    return World((0.0, 0.0, 0.0), (sx, sy, sz), boxes, start=start, goal=goal, meta=meta)


def paper_city(seed: int = 0) -> World:
    """The paper's 500 m city with start (10, 10, 1) and goal (470, 420, 50)."""
    return random_city(seed)


def scaled_city(n_buildings: int, seed: int = 0, height_m: float = 500.0) -> World:
    """A :func:`random_city` with about ``n_buildings`` buildings at the paper city's density.

    The ground is grown, not crowded: the side is the multiple of the 50 m lot closest to
    ``sqrt(n_buildings / fill)`` lots (so ~60 buildings gives the paper's 500 m square).
    The task spans the city, mirroring the paper's: start (10, 10, 1) in one corner, goal
    (L - 30, L - 80, 50) near the opposite one.  The actual count varies with the seed
    (``len(world.obstacles)``).
    """
    n = int(n_buildings)
    if n < 1:
        raise InputError(f"scaled_city: n_buildings must be >= 1, got {n_buildings!r}")
    lot_m, fill = 50.0, 0.55
    lots = max(2, int(round(np.sqrt(n / fill))))
    side = lots * lot_m
    w = random_city(seed, size=(side, side, height_m), start=(10.0, 10.0, 1.0),
                    goal=(side - 30.0, side - 80.0, 50.0), lot_m=lot_m, fill=fill)
    w.meta["scaled_for"] = n
    return w
