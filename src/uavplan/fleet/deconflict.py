"""``uavplan.deconflict(world, missions, separation)``: strategic deconfliction of a fleet.

1. Every mission's route options (one per altitude layer, the lowest preferred) are planned on their own
   (:mod:`.routes`; parallel on Dask when a client is given).
2. Prioritised planning, first come first served (earliest departure first): each mission
   takes the slot with the smallest arrival delay among (route option, speed factor,
   departure delay) that the space-time reservations (:mod:`.reservation`) find clear of
   every drone already placed.  Speed change is a time scaling of the trajectory (same
   geometry; speeds divided by the factor, accelerations by its square: the vehicle's limits
   still hold).
3. Conflict-based search (CBS) where prioritised planning fails: the failing mission and the
   few drones blocking its earliest slots are lifted out and re-planned together by a
   bounded best-first search over a constraint tree (:meth:`_Placer.repair`); kept if it
   finds a joint conflict-free assignment, else everything stays as it was.
4. Missions that still cannot be fitted in their window are reported with the reason.
5. The independent exact checker (:mod:`.conflicts`) audits the result; a pair it flags
   (never expected) is resolved by unplanning the later mission with that reason, so the
   plans returned are conflict-free by the checker's own account.

Delay of a mission = its arrival time minus the arrival of its preferred route flown at
full speed from ``earliest_s`` (so other layers and slower speeds count as delay too).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_seed, is_finite_number
from ..errors import InputError, MissionError
from ..flight.vehicle import load_vehicle
from .conflicts import check_conflicts
from .conflicts import warmup as warmup_checker
from .io import MAX_CLOCK_S, Plan, PlansFile, Separation
from .reservation import ReservationTable, clear_of, max_speeds
from .reservation import warmup as warmup_reservation
from .routes import RouteConfig, plan_options, trajectory_seconds


@dataclass
class DeconflictResult:
    success: bool  # every mission fitted and the checker finds no conflict
    message: str
    plans: list  # Plan, in mission order
    unplanned: list  # [{"id", "reason"}]
    metrics: dict
    separation: Separation = field(default_factory=Separation)
    conflicts_before: list = field(default_factory=list)  # Conflict of the undeconflicted preferred plans
    before: list = field(default_factory=list)  # Plan: preferred routes at full speed from earliest_s

    def __bool__(self):
        return bool(self.success)

    def to_plans_file(self, world_ref=None, max_before: int = 5000) -> PlansFile:
        pf = PlansFile(world_ref, self.separation, self.plans, self.unplanned, self.metrics)
        pf.conflicts_before = [c.to_dict() for c in self.conflicts_before[:max_before]]
        return pf

    def save(self, path, world_ref=None) -> None:
        from .._io import write_json

        pf = self.to_plans_file(world_ref)
        d = pf.to_dict()
        d["conflicts_before"] = pf.conflicts_before
        write_json(path, d)


@dataclass
class _Slot:
    option: int
    speed: float
    delay: float


def _samples(opt, speed: float, step: float):
    """Plan samples of a route option flown ``speed`` times slower: every ``step`` s and at
    every vertex of its polyline, each ON the polyline (so the linear motion between two
    samples stays on one free segment: sampling never cuts a corner into a building).
    Returns times from 0, positions, and how far the samples' linear motion strays from
    the trajectory (metres, at the trajectory's own samples)."""
    opt.ensure()
    P = opt.path
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    sv = np.r_[0.0, np.cumsum(seg)]
    total = opt.s[-1]
    # when the trajectory reaches each vertex (its arc length is non-decreasing)
    k = np.clip(np.searchsorted(opt.s, sv * (total / sv[-1]) if sv[-1] > 0 else sv, side="left"), 1, len(opt.s) - 1)
    s0, s1 = opt.s[k - 1], opt.s[k]
    target = sv * (total / sv[-1]) if sv[-1] > 0 else sv
    f = np.where(s1 > s0, (target - s0) / np.where(s1 > s0, s1 - s0, 1.0), 1.0)
    tv = opt.t[k - 1] + np.clip(f, 0.0, 1.0) * (opt.t[k] - opt.t[k - 1])
    dur = opt.duration
    ts = np.union1d(np.r_[np.arange(0.0, dur, step / speed), dur], tv)
    ts = ts[np.r_[True, np.diff(ts) > 1e-6]]
    ts[-1] = dur
    s_at = np.clip(np.interp(ts, opt.t, opt.s) * (sv[-1] / total if total > 0 else 1.0), 0.0, sv[-1])
    p = np.column_stack([np.interp(s_at, sv, P[:, a]) for a in range(3)])
    p[0], p[-1] = P[0], P[-1]
    lin = np.column_stack([np.interp(opt.t, ts, p[:, a]) for a in range(3)])
    err = float(np.max(np.linalg.norm(lin - opt.p, axis=1))) if len(opt.p) else 0.0
    return ts * speed, p, err


class _Placer:
    def __init__(self, world, missions, opts, sep, cfg):
        self.missions, self.opts, self.sep, self.cfg = missions, opts, sep, cfg
        self.h = sep.horizontal_m + cfg["buffer_m"]
        self.v = sep.vertical_m + cfg["buffer_m"]
        self.table = ReservationTable(self.h, self.v, cfg["narrow_step_s"])
        self.placed: dict[int, tuple] = {}  # mission -> (slot, t, p, speeds)
        self.cache: dict = {}
        self.computed: set = set()  # (mission, option) trajectories computed during placement
        self.tries = 0
        self.cbs_nodes = 0  # constraint-tree nodes expanded by the repair, all missions

    def shape(self, i, o, s):
        key = (i, o, s)
        if key not in self.cache:
            t, p, err = _samples(self.opts[i].options[o], s, self.cfg["sample_step_s"])
            self.cache[key] = (t, p, err, max_speeds(t, p))
        return self.cache[key]

    def motion(self, i, slot):
        t, p, _, sp = self.shape(i, slot.option, slot.speed)
        return t + (self.missions[i].earliest_s + slot.delay), p, sp

    def blockers(self, i, slot, stop_at_first=True):
        t, p, sp = self.motion(i, slot)
        return self.table.blockers(t, p, sp, first_only=stop_at_first), t, p, sp

    def commit(self, i, slot, t, p, sp):
        self.table.add(i, t, p, sp)
        self.placed[i] = (slot, t, p, sp)

    def release(self, i):
        self.table.remove(i)
        return self.placed.pop(i)

    def slots(self, i):
        """(arrival delay, slot) in increasing arrival delay, lazily.  An option whose
        trajectory is not computed yet enters with its lower-bound duration and is computed
        when that entry comes up (then re-entered with its true duration), so the order is
        exact while most alternatives are never computed."""
        m, mo = self.missions[i], self.opts[i]
        base = mo.options[0].duration
        window = m.latest_s - m.earliest_s
        step = self.cfg["delay_step_s"]
        heap = []
        for o, opt in enumerate(mo.options):
            for s in self.cfg["speed_factors"]:
                dur = (opt.duration if opt.ready else opt.lower_bound_s) * s
                if dur <= window + 1e-9:
                    heapq.heappush(heap, (dur - base, o, s, 0, opt.ready))
        while heap:
            a, o, s, k, exact = heapq.heappop(heap)
            opt = mo.options[o]
            if not exact:
                if opt.ensure().failed:
                    continue
                dur = opt.duration * s
                self.computed.add((i, o))
                if dur <= window + 1e-9:
                    heapq.heappush(heap, (dur - base, o, s, 0, True))
                continue
            yield a, _Slot(o, s, k * step)
            dur = opt.duration * s
            if (k + 1) * step + dur <= window + 1e-9:
                heapq.heappush(heap, (dur - base + (k + 1) * step, o, s, k + 1, True))

    def place(self, i, max_tries=None):
        """Reserve the earliest-arriving clear slot of mission ``i``; returns True if found."""
        max_tries = self.cfg["max_tries"] if max_tries is None else max_tries
        for n, (_, slot) in enumerate(self.slots(i)):
            if n >= max_tries:
                return False
            self.tries += 1
            blk, t, p, sp = self.blockers(i, slot)
            if not blk:
                self.commit(i, slot, t, p, sp)
                return True
        return False

    def repair(self, i) -> bool:
        """Conflict-based search where prioritised planning failed for mission ``i``.

        Agents: ``i`` and the placed drones blocking its earliest slots (the slots blocked
        by the fewest drones first, at most ``cbs_agents`` agents).  They are lifted out of
        the reservations; every other drone stays reserved (a fixed obstacle in space-time).
        Each agent's plan is its earliest-arriving slot that is clear of the reservations
        and not forbidden by its constraints.  A node of the constraint tree holds the
        constraints (per agent, the slots it may not take) and the agents' plans; its cost
        is the sum of their arrival delays.  Best-first: the cheapest node is expanded; if
        no two agents' plans conflict, they are committed; else the first conflicting pair
        (a, b) splits it into two children, one forbidding a its slot, one forbidding b
        its slot (any solution avoids at least one of the two, so no solution is lost).
        Bounded by ``cbs_nodes`` expansions; on failure nothing changes."""
        cfg = self.cfg
        ranked = []
        for n, (_, slot) in enumerate(self.slots(i)):
            if n >= cfg["repair_slots"]:
                break
            blk = self.blockers(i, slot, stop_at_first=False)[0]
            if 0 < len(blk) <= cfg["repair_max_blockers"]:
                ranked.append((len(blk), n, blk))
        if not ranked:
            return False
        agents = [i]
        for _, _, blk in sorted(ranked):
            new = [j for j in blk if j not in agents]
            if len(agents) + len(new) <= cfg["cbs_agents"]:
                agents += new
        saved = {j: self.release(j) for j in agents[1:]}
        clear = {a: ([], self.slots(a)) for a in agents}  # each agent's clear slots, found lazily
        budget = {"scans": 0}

        def clear_slot(a, k):
            """The k-th slot of agent a clear of the reservations (None past its window)."""
            found, gen = clear[a]
            while len(found) <= k:
                if budget["scans"] >= cfg["max_tries"] * len(agents):
                    return None
                nxt = next(gen, None)
                if nxt is None:
                    return None
                budget["scans"] += 1
                arr, slot = nxt
                blk, t, p, sp = self.blockers(a, slot)
                if not blk:
                    found.append((arr, slot, t, p, sp))
            return found[k]

        def plan(a, forbidden):
            k = 0
            while True:
                c = clear_slot(a, k)
                if c is None or _key(c[1]) not in forbidden:
                    return c
                k += 1

        def first_conflict(sol):
            for x in range(len(agents)):
                for y in range(x + 1, len(agents)):
                    a, b = sol[agents[x]], sol[agents[y]]
                    if clear_of(a[2], a[3], b[2], b[3], self.h, self.v, cfg["narrow_step_s"], (a[4], b[4])) is not None:
                        return agents[x], agents[y]
            return None

        root = {a: plan(a, frozenset()) for a in agents}
        ok = False
        if all(v is not None for v in root.values()):
            tie = 0
            heap = [(sum(v[0] for v in root.values()), tie, {a: frozenset() for a in agents}, root)]
            expanded = 0
            while heap and expanded < cfg["cbs_nodes"]:
                cost, _, cons, sol = heapq.heappop(heap)
                expanded += 1
                pair = first_conflict(sol)
                if pair is None:
                    for a in agents:
                        _, slot, t, p, sp = sol[a]
                        self.commit(a, slot, t, p, sp)
                    ok = True
                    break
                for a in pair:
                    forbidden = cons[a] | {_key(sol[a][1])}
                    alt = plan(a, forbidden)
                    if alt is None:
                        continue
                    child = dict(sol)
                    child[a] = alt
                    tie += 1
                    heapq.heappush(heap, (cost - sol[a][0] + alt[0], tie, {**cons, a: forbidden}, child))
            self.cbs_nodes += expanded
        if not ok:
            for j, (s_j, t_j, p_j, sp_j) in saved.items():
                self.commit(j, s_j, t_j, p_j, sp_j)
        return ok


def _key(slot):
    return (slot.option, slot.speed, slot.delay)


DEFAULTS = dict(buffer_m=1.0, sample_step_s=1.0, narrow_step_s=0.25, delay_step_s=1.0,
                speed_factors=(1.0, 1.25, 1.5), max_tries=4000, repair=True, repair_slots=30,
                repair_max_blockers=3, cbs_agents=6, cbs_nodes=400)


def default_layers(world, missions, sep: Separation, count: int = 4) -> tuple:
    """Cruise altitudes above the pads, one vertical minimum plus 5 m apart, below the ceiling."""
    pads = max(max(m.start[2], m.goal[2]) for m in missions)
    spacing = sep.vertical_m + 5.0
    top = world.hi[2] - 5.0
    return tuple(float(pads + k * spacing) for k in range(1, count + 1) if pads + k * spacing <= top)


def deconflict(world, missions, separation=None, *, planner: str = "drrt_plus", seed: int = 0, vehicle=None,
               layers=None, mapper=None, plan_options_=None, **settings) -> DeconflictResult:
    """Plan every mission and deconflict the fleet (see the module docstring).

    ``missions``: :class:`~uavplan.fleet.io.Mission` list (or a Fleet, whose world and
    separation are then used when not given); ``separation``: a Separation or a dict
    ``{"horizontal_m", "vertical_m"}``; ``layers``: cruise altitudes (default
    :func:`default_layers`); ``mapper(func, items) -> list``: where the per-mission route
    planning runs (e.g. ``uavplan.experiments.dask_backend.dask_map(client)``; default: here);
    ``settings``: any of :data:`DEFAULTS`.
    """
    from .io import Fleet

    if isinstance(missions, Fleet):
        world = missions.world if world is None else world
        separation = missions.separation if separation is None else separation
        missions = missions.missions
    if isinstance(separation, dict):
        separation = Separation(separation.get("horizontal_m", 30.0), separation.get("vertical_m", 15.0))
    sep = separation or Separation()
    seed = check_seed(seed, "seed")
    unknown = sorted(set(settings) - set(DEFAULTS))
    if unknown:
        raise InputError(f"deconflict: unknown setting(s) {', '.join(unknown)} (valid: {', '.join(DEFAULTS)})")
    cfg = {**DEFAULTS, **settings}
    b = cfg["buffer_m"]
    if not (is_finite_number(b) and 0 <= b <= 1e5):  # as the separation minima: 100 km is a unit slip
        raise InputError(f"buffer_m must be a non-negative number of metres up to 1e5, got {b!r}")
    cfg["speed_factors"] = tuple(sorted({1.0, *map(float, cfg["speed_factors"])}))
    if any(s < 1.0 for s in cfg["speed_factors"]):
        raise InputError("speed factors must be >= 1 (a trajectory is already at the vehicle's limits)")
    missions = list(missions)
    if not missions:
        raise InputError("deconflict: no missions")
    if len({m.id for m in missions}) != len(missions):
        raise InputError("deconflict: mission ids must be unique")
    for m in missions:
        # a clock past MAX_CLOCK_S cannot hold the trajectories' samples apart (at 1e16 s a
        # float steps by 2 s): the plans written would fail their own strictly-increasing check
        if not (0.0 <= m.earliest_s < m.latest_s <= MAX_CLOCK_S):
            raise MissionError(f"mission {m.id}: need 0 <= earliest_s < latest_s <= {MAX_CLOCK_S:g} s, got "
                             f"{m.earliest_s:g} and {m.latest_s:g}", mission=m.id)
    for m in missions:  # a point inside a building is bad input, as in plan (exit 2)
        for what, q in [("start", m.start), ("goal", m.goal)] + [(f"via[{j}]", v) for j, v in enumerate(m.via)]:
            q = np.asarray(q, float)
            if not world.point_free(q):
                where = "outside the world bounds" if not world.in_bounds(q) else "inside an obstacle"
                raise MissionError(f"mission {m.id}: {what} {q.tolist()} is {where}", mission=m.id)
    # every vehicle named is read now: a name that is not one is bad input (exit 2), not a
    # mission left unplanned after the others were planned
    load_vehicle(vehicle)
    for m in missions:
        if m.vehicle is not None:
            try:
                load_vehicle(m.vehicle)
            except InputError as e:
                raise MissionError(f"mission {m.id}: {e}", mission=m.id) from None
    layers = default_layers(world, missions, sep) if layers is None else tuple(float(h) for h in layers)
    for h in layers:  # a cruise altitude outside the world is a typo, not a mission that cannot fit
        if not (np.isfinite(h) and world.lo[2] < h < world.hi[2]):
            raise InputError(f"layer {h:g} m is outside the world's heights ({world.lo[2]:g}..{world.hi[2]:g} m)")
    warmup_checker()
    warmup_reservation()
    from ..api import warmup as warmup_planner
    from ..postprocess import warmup as warmup_postprocess

    from ..flight.trajectory import warmup as warmup_trajectory

    warmup_planner(planner)  # compile before the clock starts
    warmup_postprocess()
    warmup_trajectory()

    t0 = time.perf_counter()
    rcfg = RouteConfig(planner=planner, seed=seed, layers=layers, vehicle=vehicle,
                       plan_options=tuple(sorted((plan_options_ or {}).items())), eager=mapper is not None)
    opts = plan_options(world, missions, rcfg, mapper=mapper)
    t_routes = time.perf_counter() - t0

    placer = _Placer(world, missions, opts, sep, cfg)
    reasons: dict[int, str] = {}
    order = sorted(range(len(missions)), key=lambda i: (missions[i].earliest_s, i))
    failed = []
    t1 = time.perf_counter()
    for i in order:
        m, mo = missions[i], opts[i]
        if not mo.options:
            reasons[i] = mo.reason
            continue
        fastest = min(o.duration if o.ready else o.lower_bound_s for o in mo.options)
        if fastest > m.latest_s - m.earliest_s:
            reasons[i] = (f"the fastest route takes {fastest:.1f} s but the window [{m.earliest_s:g}, "
                          f"{m.latest_s:g}] s allows {m.latest_s - m.earliest_s:.1f} s")
            continue
        if not placer.place(i):
            failed.append(i)
    repaired = 0
    for i in failed:
        if cfg["repair"] and placer.repair(i):
            repaired += 1
        else:
            reasons[i] = (f"no conflict-free slot in the window [{missions[i].earliest_s:g}, "
                          f"{missions[i].latest_s:g}] s (tried {cfg['max_tries']} slots"
                          f"{' and a conflict-based search' if cfg['repair'] else ''})")
    t_reserve = time.perf_counter() - t1

    plans = _build_plans(missions, opts, placer)
    # audit with the independent exact checker; never hand out a conflicting pair
    t2 = time.perf_counter()
    found = check_conflicts(plans, sep)
    audit_dropped = 0
    while found:
        idx = {p.id: k for k, p in enumerate(plans)}
        c = found[0]
        ia, ib = (missions_index := {m.id: k for k, m in enumerate(missions)})[c.a], missions_index[c.b]
        later = max((ia, ib), key=lambda k: (missions[k].earliest_s, k))
        reasons[later] = (f"internal: the independent checker found a conflict with "
                          f"{c.a if later == ib else c.b} at t={c.t_start:.2f} s")
        plans.pop(idx[missions[later].id])
        audit_dropped += 1
        found = check_conflicts(plans, sep)
    t_check = time.perf_counter() - t2

    before = [Plan(m.id, m.earliest_s, opts[i].options[0].t + m.earliest_s, opts[i].options[0].p)
              for i, m in enumerate(missions) if opts[i].options]
    before_thin = [Plan(b.id, b.depart_s, *_samples_from(b, cfg["sample_step_s"])) for b in before]
    conflicts_before = check_conflicts(before_thin, sep)

    unplanned = [{"id": missions[i].id, "reason": reasons[i]} for i in sorted(reasons)]
    delays = np.array([p.extra["delay_s"] for p in plans]) if plans else np.zeros(0)
    layer_used = sum(1 for p in plans if p.extra["route_rank"] > 0)
    slowed = sum(1 for p in plans if p.extra["speed_factor"] > 1.0)
    delayed = sum(1 for p in plans if p.extra["depart_delay_s"] > 0)
    metrics = {
        "missions": len(missions), "planned": len(plans), "unplanned": len(unplanned),
        "fitted_fraction": len(plans) / len(missions),
        "conflicts": 0, "conflicts_before": len(conflicts_before),
        "total_delay_s": float(delays.sum()), "max_delay_s": float(delays.max()) if len(delays) else 0.0,
        "median_delay_s": float(np.median(delays)) if len(delays) else 0.0,
        "mean_delay_s": float(delays.mean()) if len(delays) else 0.0,
        "delayed_departures": delayed, "layer_changes": layer_used, "speed_changes": slowed,
        "repaired": repaired, "audit_dropped": audit_dropped, "slot_tries": placer.tries,
        "sample_error_max_m": max((p.extra["sample_error_m"] for p in plans), default=0.0),
        "trajectories_on_demand": len(placer.computed), "cbs_nodes": placer.cbs_nodes,
        "trajectory_s": trajectory_seconds(opts),
        "route_planning_s": t_routes, "reservation_s": t_reserve, "check_s": t_check,
        "planning_time_s": t_routes + t_reserve + t_check,
        "separation": sep.to_dict(), "layers_m": list(layers), "planner": planner, "seed": seed,
    }
    ok = not unplanned
    msg = (f"{len(plans)} of {len(missions)} missions planned, 0 conflicts"
           + (f", {len(unplanned)} could not be fitted" if unplanned else ""))
    return DeconflictResult(ok, msg, plans, unplanned, metrics, sep, conflicts_before, before_thin)


def _samples_from(plan, step):
    t, p = plan.t, plan.p
    ts = np.arange(t[0], t[-1], step)
    ts = np.append(ts[ts < t[-1] - 1e-6], t[-1])
    return ts, np.column_stack([np.interp(ts, t, p[:, k]) for k in range(3)])


def _build_plans(missions, opts, placer) -> list:
    plans = []
    for i, m in enumerate(missions):
        if i not in placer.placed:
            continue
        slot, t, p, _ = placer.placed[i]
        opt = opts[i].options[slot.option]
        base = min(o.duration for o in opts[i].options if o.ready)  # fastest computed; the rest cannot beat it
        err = placer.shape(i, slot.option, slot.speed)[2]
        arrival = float(t[-1])
        extra = {"route": opt.name, "route_rank": slot.option, "layer_m": opt.layer_m, "speed_factor": slot.speed,
                 "depart_delay_s": slot.delay, "delay_s": round(arrival - (m.earliest_s + base), 6),
                 "arrival_s": arrival, "sample_error_m": round(err, 4)}
        plans.append(Plan(m.id, float(t[0]), t, p, extra))
    return plans
