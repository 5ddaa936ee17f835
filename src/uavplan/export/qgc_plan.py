"""QGroundControl ``.plan`` (JSON) missions.

A take-off (MAV_CMD_NAV_TAKEOFF, command 22) at the start, then one waypoint
(MAV_CMD_NAV_WAYPOINT, command 16) per thinned waypoint after it, each leg preceded by a
speed change (MAV_CMD_DO_CHANGE_SPEED, 178, frame 2: ground speed, the trajectory's speed on
that leg) when the mission carries leg speeds and the speed changes, and the end the mission
asks for: a landing at the goal (MAV_CMD_NAV_LAND, 21), a return to launch (20, frame 2) or a
hold at the goal (MAV_CMD_NAV_LOITER_UNLIM, 17).  Positional items are in frame 3
(MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home, which is the ground below the start),
each a ``SimpleItem`` with ``AltitudeMode`` 1 (relative) and ``AMSLAltAboveTerrain`` null,
as QGroundControl writes them.  ``plannedHomePosition`` is [lat, lon, AMSL altitude] of
the ground below the start.  ``geoFence`` holds the no-fly zones and geozones the path was
planned around as exclusion polygons / circles (:mod:`.fence`): QGC fences are 2D, so a
zone the path flies over or under is left out (a fence would forbid the path) and
reported; ``rallyPoints`` is empty.
"""

from __future__ import annotations

FIRMWARE = {"px4": 12, "ardupilot": 3, "generic": 0}  # MAV_AUTOPILOT
VEHICLE = {"multirotor": 2, "fixedwing": 1, "vtol": 20}  # MAV_TYPE (quadrotor, fixed wing, VTOL)
ALTITUDE_MODE_RELATIVE = 1
FRAME_RELATIVE_ALT = 3
CMD_TAKEOFF, CMD_WAYPOINT = 22, 16
FRAME_MISSION = 2  # MAV_FRAME_MISSION: items without a position


def _item(jump_id: int, command: int, lat: float, lon: float, rel_alt: float, params4) -> dict:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": float(rel_alt),
        "AltitudeMode": ALTITUDE_MODE_RELATIVE,
        "autoContinue": True,
        "command": command,
        "doJumpId": jump_id,
        "frame": FRAME_RELATIVE_ALT,
        "params": [*params4, float(lat), float(lon), float(rel_alt)],
        "type": "SimpleItem",
    }


def _command(jump_id: int, command: int, params7) -> dict:
    return {"autoContinue": True, "command": command, "doJumpId": jump_id, "frame": FRAME_MISSION,
            "params": [float(x) for x in params7], "type": "SimpleItem"}


def to_plan(mission, firmware: str = "px4", vehicle_type: str = "multirotor", cruise_speed: float | None = None,
            hover_speed: float = 5.0, hold_s: float = 0.0, acceptance_m: float = 1.0) -> dict:
    """The ``.plan`` object for a :class:`uavplan.export.mission.Mission`.

    Waypoint params: hold time ``hold_s``, acceptance radius ``acceptance_m`` (the
    vehicle counts a waypoint reached within it; keep it at most the thinning tolerance),
    pass radius 0, yaw null (NaN in MAVLink: keep the heading logic of the autopilot)."""
    from ..errors import InputError

    if firmware not in FIRMWARE:
        raise InputError(f"--firmware must be one of {', '.join(FIRMWARE)}, got {firmware!r}")
    if vehicle_type not in VEHICLE:
        raise InputError(f"--vehicle-type must be one of {', '.join(VEHICLE)}, got {vehicle_type!r}")
    if cruise_speed is None:  # the fastest leg of the trajectory, else QGC's usual 15 m/s
        cruise_speed = float(max(mission.leg_speeds)) if mission.leg_speeds is not None and len(mission.leg_speeds) \
            else 15.0
    for name, v in (("cruise speed", cruise_speed), ("hover speed", hover_speed)):
        if not (0 < v <= 150):  # the vehicles' speed range (uavplan.flight.vehicle)
            raise InputError(f"{name} must be in (0, 150] m/s, got {v}")
    from .speeds import CMD_DO_CHANGE_SPEED, CMD_LAND, CMD_LOITER_UNLIM, CMD_RTL, SPEED_TYPE_GROUND

    g, rel = mission.geo, mission.rel_alt
    items = [_item(1, CMD_TAKEOFF, g[0, 0], g[0, 1], rel[0], [0.0, 0.0, 0.0, None])]
    speeds = mission.leg_speeds
    last = None
    for k in range(1, len(g)):
        if speeds is not None and speeds[k - 1] != last:
            last = float(speeds[k - 1])
            items.append(_command(len(items) + 1, CMD_DO_CHANGE_SPEED, [SPEED_TYPE_GROUND, last, -1, 0, 0, 0, 0]))
        items.append(_item(len(items) + 1, CMD_WAYPOINT, g[k, 0], g[k, 1], rel[k],
                           [float(hold_s), float(acceptance_m), 0.0, None]))
    if mission.end == "land":  # straight down at the goal (PX4 ignores the altitude)
        items.append(_item(len(items) + 1, CMD_LAND, g[-1, 0], g[-1, 1], 0.0, [0.0, 0.0, 0.0, None]))
    elif mission.end == "rtl":
        items.append(_command(len(items) + 1, CMD_RTL, [0, 0, 0, 0, 0, 0, 0]))
    elif mission.end == "hover":
        items.append(_item(len(items) + 1, CMD_LOITER_UNLIM, g[-1, 0], g[-1, 1], rel[-1], [0.0, 0.0, 0.0, None]))
    h = mission.home
    from .fence import Fence, qgc_geofence

    return {
        "fileType": "Plan",
        "geoFence": qgc_geofence(mission.fence or Fence()),
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": float(cruise_speed),
            "firmwareType": FIRMWARE[firmware],
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": float(hover_speed),
            "items": items,
            "plannedHomePosition": [float(h[0]), float(h[1]), float(h[2])],
            "vehicleType": VEHICLE[vehicle_type],
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
