"""The front door: ``uavplan.plan(world, start, goal, method=..., seed=..., **options)``.

Like ``scipy.optimize.minimize``, one call for every method and one result type
(:class:`PlanResult`) with the same fields whatever the method.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from . import planners, progress
from .airspace import AIRSPACE_PARAMS, apply_airspace
from .checks import check_seed, vec3
from .errors import InputError, PointError
from .geopoint import degree_hint, to_local_point
from .metrics import compute_metrics, path_length
from .params import Param
from .planners.base import Problem
from .postprocess import POSTPROCESS_PARAMS, postprocess
from .result import RESULT_FORMAT, PlanResult  # noqa: F401 - the front door's result type
from .postprocess import warmup as warmup_postprocess
from .smoothing import bspline_smooth
from .world import World, load_world
from .world.enclosure import FULL_CELLS, QUICK_WINDOWS_M, enclosed_message, separated
from .world.endpoints import escape_leg, in_interior

#: options every method accepts, on top of its own parameters
COMMON_PARAMS = [
    Param("smooth", True, bool, doc="apply the collision-safe cubic B-spline smoother to the raw path"),
    Param("samples_per_span", 8, int, 1, 256, doc="smoothed-curve samples per B-spline knot span"),
    *AIRSPACE_PARAMS,  # ceiling_m, clearance_m; no_fly= is taken apart (it is not a scalar)
    *POSTPROCESS_PARAMS,  # postprocess (default: not spec.paper), max_turn_deg, ...
]

_warm: set[str] = set()


def resolve_options(method: str, options: dict) -> tuple[Any, dict]:
    """Validate options against the method's declared parameters (plus the common ones);
    returns (spec, full parameter dict).  Unknown or out-of-range values raise InputError."""
    spec = planners.get(method)
    declared = {p.name: p for p in spec.params}
    for p in COMMON_PARAMS:
        declared.setdefault(p.name, p)
    unknown = sorted(set(options) - set(declared))
    if unknown:
        raise InputError(f"{method}: unknown option(s) {', '.join(unknown)} "
                         f"(valid: {', '.join(sorted(declared))})")
    params = {}
    for name, p in declared.items():
        default = spec.smooth_default if name == "smooth" else p.default
        if name == "postprocess":
            default = not spec.paper  # paper-faithful planners stay faithful by default
        given = name in options and not (options[name] is None and p.default is None)
        params[name] = p.check(options[name], method) if given else default
    if spec.validate is not None:
        try:
            spec.validate(params)
        except InputError as e:  # said as the planner asked for, not the one whose checks it shares
            raise InputError(f"{method}: {e}") from None
    return spec, params


def _with_legs(path, start, s_in, goal, g_in) -> np.ndarray:
    """``path`` (from ``s_in`` to ``g_in``) with the exact legs from ``start`` and to ``goal``."""
    parts = []
    if not np.array_equal(start, s_in):
        parts.append(start[None, :])
    parts.append(path)
    if not np.array_equal(goal, g_in):
        parts.append(goal[None, :])
    return np.concatenate(parts) if len(parts) > 1 else path


def _failed(method, message, params, seed, start, goal, jit_s) -> PlanResult:
    """A result for a request refused before the search (no path can exist)."""
    empty = np.zeros((0, 3))
    metrics = compute_metrics(empty, None, success=False, time_s=0.0, smoothing_time_s=0.0, searched=0,
                              attempts=0, accepted=0)
    return PlanResult(method, False, message, empty, None, metrics, params, seed, start, goal,
                      extra={"jit_time_s": jit_s})


def _plan_on_terrain(world, start, goal, method, seed, options) -> PlanResult:
    """``dem=`` (see :mod:`uavplan.terrain`): plan in the world on the real ground, with the
    ceiling measured from that ground."""
    from .terrain import DEFAULT_CELL_M, check_on_terrain, ground_cell_note, load_terrain, terrain_world

    dem = options.pop("dem")
    if not isinstance(dem, (str, os.PathLike)):
        raise InputError(f"dem must be the path of a GeoTIFF, got {dem!r:.60}")
    dem = str(Path(dem).resolve())  # the exporter reopens it
    cell = options.pop("terrain_cell_m", DEFAULT_CELL_M)
    ceiling = options.pop("ceiling_m", None)
    terrain = load_terrain(dem, world.origin, (world.lo[:2], world.hi[:2]))
    points = [("start", world.start if start is None else start), ("goal", world.goal if goal is None else goal)]
    via = options.get("via")
    if via is not None and not isinstance(via, (str, bytes, dict)) and hasattr(via, "__len__"):
        points += [(f"via {i + 1}", p) for i, p in enumerate(via)]  # named as the mission names its stops
    for what, p in points:  # under the ground or over the AGL ceiling, said so
        check_on_terrain(world, terrain, p, what, ceiling)
    tw = terrain_world(world, terrain, ceiling, cell)
    try:
        r = plan(tw, start, goal, method=method, seed=seed, **options)
    except InputError as e:  # a point in the ground as modelled (cells at their highest ground)
        note = ground_cell_note(world, terrain, points, e, cell, options.get("clearance_m") or 0.0)
        raise e.reworded(f"{e}{note}") from None
    r.params.update(dem=str(dem), dem_fingerprint=terrain.fingerprint, terrain_cell_m=float(cell), ceiling_m=ceiling,
                    ceiling_reference="AGL (DEM)")
    r.planned_world = world
    return r


def _plan_mission(world, start, goal, via, order, return_home, method, seed, options) -> PlanResult:
    """Several stops (see :mod:`uavplan.missions`): zones are resolved once, then each leg is a plan()."""
    from .airspace import no_fly_obstacles
    from .missions import plan_mission

    names = ["start"] + [f"via {k + 1}" for k in range(len(via))] + ["goal"]
    stops = [start] + [np.asarray(to_local_point(v, world, n), float) for v, n in zip(via, names[1:-1])] + [goal]
    for k, p in enumerate(stops):
        stops[k] = _endpoint(world.replace(obstacles=[]), p, names[k])  # finite and in bounds; the legs do the rest
    geo_info = None
    if options.get("geozones") is not None:
        from .geozones import geozones_for_plan

        gz, geo_info = geozones_for_plan(options.pop("geozones"), world, options.pop("at", None),
                                         options.pop("avoid_conditional", False),
                                         pad_m=50.0 + float(options.get("clearance_m") or 0.0),
                                         stops=list(zip(names, stops)))
        options["no_fly"] = no_fly_obstacles(options.get("no_fly"), world) + gz
    elif options.get("no_fly") is not None:
        options["no_fly"] = no_fly_obstacles(options["no_fly"], world)
    options.pop("at", None), options.pop("avoid_conditional", None)
    vehicle, wind = options.pop("vehicle", None), options.pop("wind", None)  # the whole mission's
    _, params = resolve_options(method, {k: v for k, v in options.items() if k != "no_fly"})
    # the airspace limits are applied once, and the legs are planned in the derived world
    derived, zones = apply_airspace(world, params, options.pop("no_fly", None))
    limits = {"ceiling_m": options.pop("ceiling_m", None), "clearance_m": options.pop("clearance_m", 0.0)}
    for p, n in zip(stops, names):
        if not derived.in_bounds(p):
            from .airspace import binding_top

            raise InputError(f"{n} {p.tolist()} is above {binding_top(world, params['ceiling_m'])}")
        # on an obstacle's face is fine, as for one plan (World.check_endpoint; its leg escapes)
        if not derived.point_free(p) and (derived.clearance > 0 or in_interior(derived, p)):
            raise PointError(f"{n} {p.tolist()} is inside an obstacle or a no-fly zone"
                             + (f" (or within the clearance, {params['clearance_m']} m)" if params["clearance_m"] else ""),
                             name=n, reason="obstacle" if in_interior(derived, p) else "clearance")
    energy = None
    leg_options = dict(options)
    if vehicle is not None or wind is not None or params.get("cost") == "energy":
        from .flight import energy

        vehicle, wind = energy.prepare(vehicle, wind, max(float(p[2]) for p in stops))
        if params.get("cost") == "energy":  # each leg's search cost; the budget is the mission's, below
            leg_options.update(vehicle=vehicle, wind=wind)

    def plan_leg(a, b, leg_seed):
        return plan(derived, a, b, method=method, seed=leg_seed, **leg_options)

    r = plan_mission(derived, stops, method, seed, order, return_home, plan_leg, names)
    if energy is not None:
        _mission_energy(r, derived, vehicle, wind, energy)
    r.planned_world = world
    r.params.update(ceiling_m=params["ceiling_m"], clearance_m=params["clearance_m"])
    if zones is not None:
        r.params["no_fly"] = zones
    if geo_info is not None:
        r.params["geozones"] = geo_info
    return r


def _mission_energy(r, world, vehicle, wind, energy) -> None:
    """The energy figures and battery check of a mission's whole flown curve, into ``r``
    (as one plan's: SPEC section 8; over the budget it is a failure with the figures)."""
    r.params["vehicle"], r.params["wind"] = vehicle.name, str(wind)
    r.extra["vehicle"], r.extra["wind"] = vehicle.to_dict(), wind.to_dict()  # export re-checks the budget
    if not r.success:
        return
    flown = r.smoothed_path if r.smoothed_path is not None else r.path
    try:
        energy.check_wind(vehicle, wind, float(np.max(flown[:, 2])))
    except InputError as e:  # the route climbs into a wind the vehicle cannot fly
        r.success, r.message = False, f"infeasible route: {e}"
        r.metrics["success"] = False
        return
    route = energy.route_energy(flown, vehicle, wind, world)
    r.extra["energy_basis"] = route.pop("energy_basis")
    r.metrics.update(route)
    fits, figures = energy.battery_check(route["energy_wh"], vehicle)
    if not fits:
        r.success, r.message = False, f"over the battery budget: {figures}"
        r.metrics["success"] = False
        r.extra["over_budget"] = True


def _endpoint(world, p, what):
    try:
        return world.check_endpoint(p, what)
    except InputError as e:
        try:
            q = vec3(p, what)
        except InputError:  # not three finite numbers: the check's own message says so
            raise e.reworded(str(e)) from None
        if world.in_bounds([q[0], q[1], world.lo[2]]) and q[2] > world.hi[2]:
            from .airspace import binding_top

            raise e.reworded(f"{e}: it is above {binding_top(world, None)}") from None
        raise e.reworded(f"{e}{degree_hint(world, p, what)}") from None


#: the kinds of world the warm-up plans on (one small world each, ``_warm_world``)
WORLD_KINDS = ("boxes", "prisms", "voxels")


def warmup(method: str, postprocess: bool = True, kinds=WORLD_KINDS) -> float:
    """Compile the method's kernels (once per process); returns the seconds it took.
    ``postprocess=False``: only what calls without post-processing run (the paper
    planners' default, e.g. ``uavplan reproduce``); the post-processor's kernels are more
    than a third of the first compile, so they wait until a call post-processes.
    ``kinds``: the world kinds (``WORLD_KINDS``) the calls to come plan on; a prism or
    voxel world has kernels of its own (footprints, rings), compiled when one comes."""
    posts = (False, True) if postprocess else (False,)
    todo = [(k, p) for k in kinds for p in posts if _warm_key(method, k, p) not in _warm]
    if not todo:
        return 0.0
    spec = planners.get(method)
    with progress.slow_step(f"compiling the {method} kernels (numba; once after an install or a source "
                            "change, then cached on disk)"):
        return _warmup(method, spec, todo)


def world_kinds(world: World) -> tuple:
    """The kinds of obstacle in ``world`` (for :func:`warmup`); boxes always (the bounds)."""
    kinds = ["boxes"]
    if world.prisms:  # built once per world
        kinds.append("prisms")
    if world.voxels is not None:
        kinds.append("voxels")
    return tuple(kinds)


def _warm_key(method: str, kind: str, post: bool) -> str:
    return f"{method}:{kind}" + ("+postprocess" if post else "")


def _warmup(method, spec, todo) -> float:
    t0 = time.perf_counter()
    if "_collision" not in _warm:
        w = World((0, 0, 0), (1, 1, 1))
        w.segments_free(np.zeros((1, 3)), np.ones((1, 3)))
        w.points_free(np.zeros((1, 3)))
        w.first_collision(np.zeros((2, 3)))
        _warm.add("_collision")
    if spec.warmup is not None and method not in _warm:
        spec.warmup()
        _warm.add(method)
    keys = [_warm_key(method, k, p) for k, p in todo]
    _warm.update(keys)  # before the calls below, which come through plan() again
    try:
        _warm_calls(method, todo)
    except BaseException:
        _warm.difference_update(keys)
        raise
    return time.perf_counter() - t0


#: options that keep the warm-up calls short (only those the method declares are used)
_WARM_OPTIONS = {"max_iterations": 300, "n_iterations": 2, "n_ants": 4}


def _warm_world(kind: str) -> World:
    """A small world of one kind (boxes, prisms, voxels) with an obstacle between start
    and goal, so that every branch of the search and smoothing runs."""
    from .world.model import Box, Prism, VoxelGrid

    task = {"start": (4, 4, 2), "goal": (56, 56, 6)}
    if kind == "boxes":
        return World((0, 0, 0), (60, 60, 40), [Box((20, 0, 0), (30, 40, 25)), Box((35, 30, 0), (45, 60, 20))],
                     **task)
    if kind == "prisms":
        ell = [[20, 0], [30, 0], [30, 30], [45, 30], [45, 40], [20, 40]]
        return World((0, 0, 0), (60, 60, 40), [Prism((ell,), 0, 25), Prism(([[40, 45], [55, 45], [48, 55]],), 0, 15)],
                     **task)
    occ = np.zeros((30, 30, 20), np.uint8)
    occ[10:15, 0:20, 0:12] = 1
    return World((0, 0, 0), (60, 60, 40), voxels=VoxelGrid(occ, (0, 0, 0), 2.0), **task)


def _warm_calls(method: str, todo) -> None:
    """Real, untimed calls of ``method`` for each (world kind, post-processing) in
    ``todo``, with and without clearance: numba loads each compiled specialisation lazily,
    on its first call from Python, and each first Python-side call has its own costs;
    doing them here keeps both out of the timed search and smoothing of the caller's first
    call."""
    declared = {p.name for p in planners.get(method).params}
    opts = {k: v for k, v in _WARM_OPTIONS.items() if k in declared}
    worlds = {}
    for kind, post in todo:
        w = worlds.setdefault(kind, _warm_world(kind))
        for clearance in (0.0, 1.0):
            plan(w, method=method, seed=0, clearance_m=clearance, postprocess=post, **opts)


class _EnergyRanker:
    """``Problem.rank_cost`` of ``cost="energy"``: each candidate route post-processed as
    plan() would (the raw route without ``postprocess``) and flown in the wind along its
    trajectory (``energy.cheaper_route``: route_energy, what ``uavplan fly`` flies); its
    cost is that energy (Wh).  The curves are kept, so plan() does not post-process twice."""

    def __init__(self, world, params, seed, vehicle, wind, energy):
        self.world, self.params, self.seed = world, params, seed
        self.vehicle, self.wind, self.energy = vehicle, wind, energy
        self.posts: dict[bytes, Any] = {}
        self.seconds = 0.0  # spent ranking (post-processing and flying), inside the planner's solve

    def _post(self, path):
        key = np.ascontiguousarray(path, float).tobytes()
        if key not in self.posts:
            p = self.params
            self.posts[key] = postprocess(self.world, path, p["max_turn_deg"], shortcut_tries=p["shortcut_tries"],
                                          seed=self.seed, restarts=p["postprocess_restarts"],
                                          tighten_passes=p["tighten_passes"])
        return self.posts[key]

    def __call__(self, paths):
        t0 = time.perf_counter()
        paths = [np.asarray(q, float).reshape(-1, 3) for q in paths]
        curves = [self._post(q).curve for q in paths] if self.params["postprocess"] else paths
        costs = self.energy.cheaper_route(curves, self.vehicle, self.wind, self.world)["energy_wh"]
        self.seconds += time.perf_counter() - t0
        return costs

    def choose(self, candidates):
        """(index, post-processing result) of the first candidate, in the planner's order,
        whose curve meets the turn limit, else the one with the smallest turn (as the
        post-processor does with the length order)."""
        best = None
        for k, cand in enumerate(candidates):
            post = self._post(cand)
            post.info.candidate = k
            if best is None or post.info.max_turn_deg < best[1].info.max_turn_deg:
                best = (k, post)
            if post.info.turn_limit_met:
                return k, post
        return best


#: options that only the energy cost reads: the shortest search of cost="energy" ignores them
_ENERGY_ONLY = frozenset({"cost", "vehicle", "wind", "turn_cost", "energy_resolution"})
_SHORTEST_KEPT = 16  # shortest searches remembered per world


def _shortest_search(spec, problem, params, seed):
    """(SearchOutput of ``spec`` with ``cost="length"``, whether it was remembered).
    cost="energy" compares its route with this one; it depends on neither the vehicle nor
    the wind, so a second energy plan of the same world and task (another wind, another
    vehicle) reuses it.  Only for A*, whose search is deterministic and exact (a sampling
    planner's may depend on its clock); only successful searches are kept, per world
    object (like its grids, World._grid_cache), and the result is the same either way."""
    run = {**params, "cost": "length"}
    if spec.name != "astar":
        return spec.solve(problem, run, seed), False
    key = (np.asarray(problem.start, float).tobytes(), np.asarray(problem.goal, float).tobytes(), seed,
           tuple(sorted((k, repr(v)) for k, v in params.items() if k not in _ENERGY_ONLY)))
    memo = problem.world.__dict__.setdefault("_shortest_cache", {})
    out = memo.get(key)
    if out is not None:
        return replace(out, path=np.array(out.path, float), extra=dict(out.extra)), True
    out = spec.solve(problem, run, seed)
    if out.success:
        while len(memo) >= _SHORTEST_KEPT:
            memo.pop(next(iter(memo)))
        memo[key] = replace(out, path=np.array(out.path, float), extra=dict(out.extra))
    return out, False


def plan(world, start=None, goal=None, method: str = "drrt_plus", seed: int = 0, **options) -> PlanResult:
    """Plan a path from ``start`` to ``goal`` in ``world`` with ``method`` (default
    ``drrt_plus``, the recommended planner; the paper's dRRT is ``method="drrt"``).

    ``world`` is a :class:`World` or a path to a world file; ``start``/``goal`` default to
    the world's own task.  ``options`` are the method's parameters (see
    ``uavplan.planners.describe()``) plus the common ones (``smooth``, ``samples_per_span``,
    ``postprocess``, ``max_turn_deg``, ...: ``COMMON_PARAMS``).  ``vehicle=`` (a Vehicle, a
    built-in name or a vehicle file) and ``wind=`` (a Wind or ``'SPEED@FROM_DEG[,ALPHA]'``)
    inform ``cost="energy"`` (A*, RRT*, Informed RRT*; drrt_plus ranks its candidate routes
    by the energy of flying each) and, with ``vehicle``, add the energy
    metrics of the route (``energy_wh``, ``battery_used_fraction``, ... see docs/energy.md).  With ``postprocess`` (default for
    the non-paper methods) ``smoothed_path`` is the shortcut, turn-limited curve of
    :mod:`uavplan.postprocess` instead of the B-spline.
    Points may be :class:`uavplan.GeoPoint` (lat, lon, alt AGL/AMSL) in a world with an
    ``origin``.  Missions (:mod:`uavplan.missions`): ``via=[p, ...]`` stops visited in order,
    ``order="best"`` for the least-cost order, ``return_home=True`` back to the start.
    Geozones (:mod:`uavplan.geozones`): ``geozones="zones.json"`` (ED-318 / ED-269),
    ``at="2026-06-01T12:00Z"`` (default now), ``avoid_conditional=False``.
    Bad input raises :class:`uavplan.InputError` (a ``ValueError``); a search that finds
    nothing returns ``success=False`` with the reason in ``message``.
    """
    if isinstance(world, (str, Path)):
        world = load_world(world)
    if not isinstance(world, World):
        raise InputError(f"world must be a World or a path to a world file, got {type(world).__name__}")
    if options.get("dem") is not None:
        return _plan_on_terrain(world, start, goal, method, seed, options)
    start = world.start if start is None else start
    goal = world.goal if goal is None else goal
    if start is None or goal is None:
        raise InputError("no start/goal given and the world defines no default task")
    start, goal = to_local_point(start, world, "start"), to_local_point(goal, world, "goal")
    seed = check_seed(seed)
    via, order, return_home = options.pop("via", None), options.pop("order", "given"), options.pop("return_home", False)
    if via is not None and (isinstance(via, (str, bytes)) or not hasattr(via, "__len__")):
        raise InputError(f"via must be a list of points, got {via!r:.60}")
    if order not in ("given", "best"):
        raise InputError(f"order must be 'given' or 'best', got {order!r}")
    if options.get("geozones") is None and (options.get("at") is not None or options.get("avoid_conditional")):
        raise InputError("at= and avoid_conditional= apply with geozones= only")
    if not isinstance(return_home, (bool, np.bool_)):  # "no" is a true string
        raise InputError(f"return_home must be True or False, got {return_home!r:.60}")
    if via is not None and len(via) or return_home:  # (an array's truth is ambiguous: never "via or []")
        return _plan_mission(world, start, goal, [] if via is None else list(via), order, return_home, method, seed,
                             options)
    planned_world = world
    no_fly = options.pop("no_fly", None)
    vehicle, wind = options.pop("vehicle", None), options.pop("wind", None)
    geozones = options.pop("geozones", None)
    at, avoid_conditional = options.pop("at", None), options.pop("avoid_conditional", False)
    spec, params = resolve_options(method, options)
    if geozones is not None:  # ED-318 / ED-269 zones active at ``at``: extra no-fly prisms
        from .airspace import no_fly_obstacles
        from .geozones import geozones_for_plan

        gz, params["geozones"] = geozones_for_plan(geozones, world, at, avoid_conditional,
                                                   pad_m=50.0 + float(params.get("clearance_m") or 0.0),
                                                   start=start, goal=goal)
        no_fly = no_fly_obstacles(no_fly, world) + gz
    world, zones = apply_airspace(world, params, no_fly, start, goal)  # ceiling, clearance, no-fly zones
    if zones is not None:
        params["no_fly"] = zones
    start = _endpoint(world, start, "start")
    goal = _endpoint(world, goal, "goal")
    # an endpoint on an obstacle's face: the planner starts (ends) at the far end of a short
    # exact leg off the face, and the leg is added to every path below
    s_in, g_in = escape_leg(world, start), escape_leg(world, goal)

    energy = None
    if vehicle is not None or wind is not None or params.get("cost") == "energy":
        from .flight import energy

        # checked before anything compiles, so that a bad vehicle or wind is one error line
        vehicle, wind = energy.prepare(vehicle, wind, max(start[2], goal[2]))
        params["vehicle"], params["wind"] = vehicle.name, str(wind)

    jit_s = warmup(method, params["postprocess"], world_kinds(world))
    if params["postprocess"]:
        jit_s += warmup_postprocess()
    if s_in is None or g_in is None:
        which = "start" if s_in is None else "goal"
        return _failed(method, f"the {which} is enclosed: it lies on obstacle faces with no free "
                       "direction out", params, seed, start, goal, jit_s)
    sep = separated(world, s_in, g_in, windows=QUICK_WINDOWS_M)  # a proof that no path exists, when cheap
    if sep is not None:
        return _failed(method, enclosed_message(*sep), params, seed, start, goal, jit_s)
    problem = Problem(world, s_in, g_in)
    ranker = None
    if energy is not None and params.get("cost") == "energy":
        problem.edge_cost = energy.EnergyCost(vehicle, wind)
        problem.rank_cost = ranker = _EnergyRanker(world, params, seed, vehicle, wind, energy)
        jit_s += energy.warmup_once()
        from .flight.trajectory import warmup_once as warm_trajectory

        jit_s += warm_trajectory()  # the route choice below flies its candidates (and corner costs fly corners)
    if spec.prepare is not None:  # after the energy model: a planner may table its corner costs here
        t0 = time.perf_counter()
        spec.prepare(problem, params)
        prepare_s = time.perf_counter() - t0
    else:
        prepare_s = 0.0

    # search
    t0, c0 = time.perf_counter(), time.thread_time()
    out = spec.solve(problem, params, seed)
    time_s, cpu_s = time.perf_counter() - t0, time.thread_time() - c0
    # a planner that ranked its candidates by energy (drrt_plus) post-processed and flew them
    # inside its solve: that time is the post-processor's, not the search's
    ranked = ranker is not None and "rank_costs" in out.extra
    rank_s = ranker.seconds if ranked else 0.0
    time_s -= rank_s

    path = np.asarray(out.path, float).reshape(-1, 3)
    success, message = bool(out.success), out.message
    if not success:  # say "enclosed" when it is provably so, rather than only the limit met
        sep = separated(world, s_in, g_in, FULL_CELLS)
        if sep is not None:
            message = f"{enclosed_message(*sep)}; the search stopped with: {message}"
    extra = dict(out.extra)
    if energy is not None:
        extra["vehicle"], extra["wind"] = vehicle.to_dict(), wind.to_dict()  # export re-checks the budget
    extra["jit_time_s"] = jit_s
    extra["prepare_s"] = prepare_s  # outside time_s: the planner's map of the world (a grid) and its memory
    candidates = [path] + [np.asarray(p, float).reshape(-1, 3) for p in out.alternatives] if success else []
    quick = list(out.quick)  # the planner's quick shortcuts of the candidates (while they stand)
    for k, cand in enumerate(candidates):
        # last line of defence: a raw path that is not free (a planner bug) is never returned
        bad = world.first_collision(cand)
        if bad != -1 or not np.allclose(cand[0], s_in):
            which = "raw path" if k == 0 else f"alternative raw path {k}"
            success, message = False, f"internal check failed: {which} segment {bad} is not free"
            path, candidates = np.zeros((0, 3)), []
            break

    flights = {}  # flown polyline (bytes) -> its route_energy, for a route the energy choice flew already
    if success and params.get("cost") == "energy" and not ranked:
        # a grid / tree path's kinks slow every trajectory down: shortcut them where that never
        # costs energy (flight layer; the result is re-checked like any raw path)
        cut = energy.energy_shortcut(world, candidates[0], vehicle, wind)
        if world.first_collision(cut) == -1:
            extra["energy_shortcut"] = {"waypoints_before": len(candidates[0]), "waypoints_after": len(cut)}
            path = candidates[0] = cut
            quick = []
        # the search's cruise model has no slow-downs at turns: fly the shortest route too (the
        # route cost="length" returns, on its own grid: A*'s energy_resolution is the energy
        # search's only) and keep whichever costs less along its trajectory, legs included, so
        # the energy route never flies dearer than the shortest (the second search is in time_s)
        t1 = time.perf_counter()
        alt, cached = _shortest_search(spec, problem, params, seed)
        alt_path = np.asarray(alt.path, float).reshape(-1, 3)
        if alt.success and len(alt_path) and world.first_collision(alt_path) == -1:
            alt_path = energy.energy_shortcut(world, alt_path, vehicle, wind, cost="length")
            choice = energy.cheaper_route([_with_legs(p, start, s_in, goal, g_in) for p in (path, alt_path)],
                                          vehicle, wind, world)
            # energy_path: the energy route as flown, whether it is kept or not
            extra["energy_choice"] = {"chosen": ["energy", "shortest"][choice["index"]],
                                      "trajectory_energy_wh": choice["energy_wh"], "shortest_cached": cached,
                                      "energy_path": choice["flown"][0].tolist()}
            if choice["index"] == 1 and world.first_collision(alt_path) == -1:
                path = candidates[0] = alt_path
                quick = []
            flights = {np.ascontiguousarray(f, float).tobytes(): m
                       for f, m in zip(choice["flown"], choice["metrics"]) if m is not None}
        time_s += time.perf_counter() - t1

    smoothed = None
    smoothing_s = smoothing_cpu_s = 0.0
    if success and params["postprocess"]:
        # the flyable curve replaces the B-spline; ``path`` stays the raw search path (of
        # the candidate whose shortcut path was the shortest)
        t1, c1 = time.perf_counter(), time.thread_time()
        if ranked:  # candidates in the planner's energy order, their curves already made
            chosen, post = ranker.choose(candidates)
        else:
            # ``world`` keeps the plan's clearance (World.with_clearance): the curve keeps and checks it too
            post = postprocess(world, candidates[0], params["max_turn_deg"], shortcut_tries=params["shortcut_tries"],
                               seed=seed, restarts=params["postprocess_restarts"],
                               tighten_passes=params["tighten_passes"], alternatives=candidates[1:],
                               quick=quick)
            chosen = post.info.candidate
        smoothed, shortcut_path, pinfo = post.curve, post.shortcut_path, post.info
        smoothing_s, smoothing_cpu_s = time.perf_counter() - t1 + rank_s, time.thread_time() - c1
        path = candidates[chosen]
        extra["postprocess"] = pinfo.to_dict()
        extra["shortcut_path"] = shortcut_path.tolist()
        if len(candidates) > 1:
            extra["candidate"] = {"chosen": chosen, "of": len(candidates)}
        if pinfo.message:
            message = f"{message}; {pinfo.message}"
    elif success:
        if len(candidates) > 1 and not ranked:  # without post-processing the shortest raw path is kept
            chosen = min(range(len(candidates)), key=lambda k: path_length(candidates[k]))
            path = candidates[chosen]
            extra["candidate"] = {"chosen": chosen, "of": len(candidates)}
        if params["smooth"]:
            t1, c1 = time.perf_counter(), time.thread_time()
            smoothed, info = bspline_smooth(world, path, params["samples_per_span"])
            smoothing_s, smoothing_cpu_s = time.perf_counter() - t1, time.thread_time() - c1
            extra["smoothing"] = info.to_dict()

    if success:
        path = _with_legs(path, start, s_in, goal, g_in)
        if smoothed is not None:
            smoothed = _with_legs(smoothed, start, s_in, goal, g_in)
        if "shortcut_path" in extra:
            extra["shortcut_path"] = _with_legs(np.asarray(extra["shortcut_path"]), start, s_in, goal,
                                                g_in).tolist()
    # CPU time of this thread beside the wall times: on a busy machine the difference is
    # the time the process waited for a core
    extra["search_cpu_s"], extra["smoothing_cpu_s"] = cpu_s, smoothing_cpu_s
    if ranked:
        extra["rank_s"] = rank_s  # in smoothing_time_s: every candidate post-processed and flown
    metrics = compute_metrics(path, smoothed, success=success, time_s=time_s,
                              smoothing_time_s=smoothing_s, searched=out.searched,
                              attempts=out.attempts, accepted=out.accepted)
    metrics["clearance_m"] = world.clearance
    metrics["clearance_met"] = None
    if success:  # the flown path keeps the clearance: checked in the world that keeps it, not assumed
        metrics["clearance_met"] = world.clearance == 0 or world.path_free(smoothed if smoothed is not None else path)
        if not metrics["clearance_met"]:
            message = f"{message}; clearance {world.clearance:g} m not met"
    if energy is not None and success:
        flown = smoothed if smoothed is not None else path
        try:
            energy.check_wind(vehicle, wind, float(np.max(flown[:, 2])))
        except InputError as e:  # the route climbs into a wind the vehicle cannot fly
            success, message = False, f"infeasible route: {e}"
            metrics["success"] = False
        else:
            route = flights.get(np.ascontiguousarray(flown, float).tobytes())
            route = dict(route) if route is not None else energy.route_energy(flown, vehicle, wind, world)
            extra["energy_basis"] = route.pop("energy_basis")
            metrics.update(route)
            fits, figures = energy.battery_check(route["energy_wh"], vehicle)
            if not fits:  # SPEC section 8: infeasible, with the figures, never silently returned
                success, message = False, f"over the battery budget: {figures}"
                metrics["success"] = False
                extra["over_budget"] = True
    return PlanResult(method, success, message, path, smoothed, metrics, params, seed,
                      start, goal, out.tree, out.history, extra, planned_world)
