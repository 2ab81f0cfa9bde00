"""Flight time and energy of a mission: straight legs, turns, acceleration, climb, descent, wind, battery.

A mission is a polyline of waypoints in metres (``(x east, y north)``, the first the launch point), a hold
time at each, and an altitude. The drone

1. climbs vertically to the altitude at ``climb_mps`` (power: hover plus ``m g v_z``);
2. flies each leg with a trapezoidal speed profile: it accelerates at ``accel_mps2`` up to its cruise ground
   speed, brakes at ``decel_mps2`` to the speed it may pass the next waypoint with, and on short legs
   never reaches cruise (triangular profile);
3. at a turn of angle θ without curved turns, passes the waypoint at ``v · max(0, cos θ)``: it keeps the part
   of its velocity that points along the new leg, so it stops for turns of 90° and more. With
   ``curved_turns`` it flies a coordinated turn of radius ``r = v² / (g · tan(bank))`` tangent to both legs
   (the arc may start at most half a leg before the waypoint; a tighter corner lowers the turn speed to
   ``sqrt(g · tan(bank) · r)``); 180° reversals still stop;
4. hovers for each hold, flies straight back to the launch point, and descends at ``descent_mps`` (hover
   power).

The launch point is the first waypoint, or ``launch_xy`` when given: the drone then climbs there, flies a
straight approach leg to the first waypoint and returns to ``launch_xy`` (one sortie of a mission split
into sorties, :mod:`farmcover.flight.sorties`). Approach and return are flown at altitude on a straight
line, over whatever lies between (land outside the field included), costed like any other leg.

Wind is a constant vector at flight altitude; the drone holds its airspeed ``fleet.speed_mps``, so its
ground speed on a track ``t`` is ``w·t + sqrt(V² - (w × t)²)``. Power is taken at the airspeed
``|v t - w|`` the drone has at ground speed ``v`` (hovering in wind costs forward-flight power), from
:class:`farmcover.flight.power.PowerModel`. Turn arcs are flown at the turn's ground speed without wind
correction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from farmcover.errors import ScenarioError
from farmcover.flight.config import FlightSection
from farmcover.flight.legs import turn_angles_deg
from farmcover.flight.power import GRAVITY_MPS2, PowerModel, energy_wh

FloatArray = NDArray[np.float64]

#: turns smaller than this are flown straight through (numerical noise, not a turn)
MIN_TURN_DEG = 0.5
#: the slowest speed a curved turn is flown at, m/s (a turn squeezed between very short legs)
MIN_TURN_SPEED_MPS = 0.5
# 3-point Gauss-Legendre nodes and weights on [0, 1] (exact for polynomials up to degree 5)
_GL_X = np.array([0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10])
_GL_W = np.array([5 / 18, 8 / 18, 5 / 18])


@dataclass(frozen=True)
class FlightReport:
    """What one mission costs in time and energy.

    Attributes:
        time_s: total time from takeoff to landing.
        energy_wh: total energy drawn from the battery.
        distance_m: horizontal distance flown (approach, survey and return; curved turns cut corners).
        turns: turn points of the survey (interior waypoints where the heading changes).
        stops: turn points where the drone comes to a standstill (for a turn or a hold).
        climb_s, survey_s, return_s, descent_s: time of each phase (survey includes holds).
        approach_s: time of the approach from a separate launch point to the first waypoint (0 without one).
        battery_wh: battery energy of the airframe.
        usable_wh: battery energy less the reserve.
    """

    time_s: float
    energy_wh: float
    distance_m: float
    turns: int
    stops: int
    climb_s: float
    survey_s: float
    return_s: float
    descent_s: float
    battery_wh: float
    usable_wh: float
    approach_s: float = 0.0

    @property
    def landing_wh(self) -> float:
        """Energy left in the battery at landing."""
        return self.battery_wh - self.energy_wh

    @property
    def battery_fraction(self) -> float:
        """Share of the battery the mission uses."""
        return self.energy_wh / self.battery_wh

    @property
    def within_battery(self) -> bool:
        """Whether the mission lands with at least the reserve left."""
        return self.energy_wh <= self.usable_wh + 1e-9


def wind_vector(flight: FlightSection) -> FloatArray:
    """``(east, north)`` velocity of the air, m/s (the wind blows *towards* ``wind_from_deg + 180``)."""
    a = math.radians(flight.wind_from_deg)
    return -flight.wind_speed_mps * np.array([math.sin(a), math.cos(a)])


def ground_speed(track: FloatArray, airspeed_mps: float, wind: FloatArray) -> float:
    """Ground speed along the unit vector ``track`` at a held airspeed, in a constant wind.

    Raises:
        ScenarioError: the wind is too strong for the drone to make headway on this track.
    """
    along = float(wind @ track)
    cross = float(wind[0] * track[1] - wind[1] * track[0])
    if abs(cross) >= airspeed_mps or along + math.sqrt(airspeed_mps**2 - cross**2) <= 0.1:
        raise ScenarioError(
            f"fleet.flight.wind_speed_mps: {float(np.hypot(*wind)):g} m/s of wind leaves no headway at "
            f"the airspeed fleet.speed_mps {airspeed_mps:g} m/s on some legs; fly faster or in less wind"
        )
    return along + math.sqrt(airspeed_mps**2 - cross**2)


def _profile(
    length: float, v0: float, v1: float, vc: float, a: float, d: float
) -> list[tuple[float, float, float]]:
    """Phases ``(duration s, start speed, end speed)`` of a trapezoidal (or triangular) speed profile."""
    if length <= 0:
        return []
    d_acc = max(0.0, (vc**2 - v0**2) / (2 * a))
    d_dec = max(0.0, (vc**2 - v1**2) / (2 * d))
    if d_acc + d_dec <= length:
        vp = vc
        cruise = length - d_acc - d_dec
    else:
        vp = math.sqrt(max(0.0, (2 * a * d * length + d * v0**2 + a * v1**2) / (a + d)))
        vp = max(vp, v0, v1)
        d_acc = (vp**2 - v0**2) / (2 * a)
        d_dec = (vp**2 - v1**2) / (2 * d)
        cruise = max(0.0, length - d_acc - d_dec)
    phases = [((vp - v0) / a, v0, vp), (cruise / vp if vp > 0 else 0.0, vp, vp), ((vp - v1) / d, vp, v1)]
    return [p for p in phases if p[0] > 0]


def _phases_energy_wh(
    power: PowerModel, wind: FloatArray, phases: list[tuple[float, float, float, float, float]]
) -> float:
    """Energy of phases ``(track x, track y, duration, v0, v1)``, ground speed linear from ``v0`` to ``v1``.

    3-point Gauss-Legendre per phase, every phase in one call of the power model: one call per phase made
    :func:`fly` 2.6 times slower (1.45 against 0.56 ms a mission on 300 random grid missions).
    """
    if not phases:
        return 0.0
    p = np.array(phases)  # [P, 5]
    v = p[:, 3:4] + (p[:, 4:5] - p[:, 3:4]) * _GL_X  # [P, 3] ground speeds at the nodes
    air = np.hypot(v * p[:, 0:1] - wind[0], v * p[:, 1:2] - wind[1])
    mean_w = np.asarray(power.power_w(air)) @ _GL_W
    return float(mean_w @ p[:, 2]) / 3600.0


@dataclass(frozen=True)
class _Route:
    """A mission as the legs :func:`fly` costs: launch, survey waypoints, back to launch.

    Zero-length legs (a waypoint repeated) are left out; ``ends`` keeps the waypoint index each remaining
    leg ends at, ``survey_points`` for the return leg.
    """

    holds: FloatArray  # hover time at each waypoint, the launch point included
    first: int  # index of the first survey waypoint (1 after a separate launch point)
    survey_points: int  # waypoints, the launch point included
    corners_xy: FloatArray  # the launch point, then the end of each leg
    ends: NDArray[np.int64]
    lengths: FloatArray
    tracks: FloatArray  # unit vector of each leg


def _route(xy: FloatArray, hold_s: FloatArray, launch_xy: FloatArray | tuple[float, float] | None) -> _Route:
    """The legs of a mission through ``xy`` that starts and ends at ``launch_xy`` (else ``xy[0]``)."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    holds = np.asarray(hold_s, dtype=np.float64).reshape(-1)
    first = 0
    if launch_xy is not None:
        p = np.vstack([np.asarray(launch_xy, dtype=np.float64).reshape(1, 2), p])
        holds = np.concatenate([[0.0], holds])
        first = 1
    route = np.vstack([p, p[:1]])  # back to launch
    seg = np.diff(route, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    nonzero = lengths > 1e-9
    seg, lengths = seg[nonzero], lengths[nonzero]
    return _Route(
        holds=holds,
        first=first,
        survey_points=p.shape[0],
        corners_xy=np.vstack([route[0], route[1:][nonzero]]),
        ends=np.arange(1, route.shape[0])[nonzero],
        lengths=lengths,
        tracks=seg / lengths[:, None] if len(lengths) else np.zeros((0, 2)),
    )


def _corners(
    route: _Route, cruise: FloatArray, flight: FlightSection
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Turn angle, speed limit and arc length at every corner; what is left of each leg flown straight.

    Returns:
        ``(angles_deg, corner_v, arc_len, straight)``: ``float64[n - 1]`` for the corners between ``n``
        legs and ``float64[n]`` for the legs. A corner where the drone holds is passed at 0, a straight one
        at cruise speed, a turn at ``v · max(0, cos θ)`` or, with curved turns, on an arc whose ends are
        cut from both legs' straight parts.
    """
    n = len(route.lengths)
    lengths, holds = route.lengths, route.holds
    angles = turn_angles_deg(route.corners_xy) if n >= 2 else np.zeros(0)
    corner_v = np.zeros(max(n - 1, 0))
    arc_len = np.zeros_like(corner_v)
    cut = np.zeros_like(corner_v)
    g_tan = GRAVITY_MPS2 * math.tan(math.radians(flight.max_bank_deg))
    for j in range(n - 1):
        wp = int(route.ends[j])  # the waypoint between leg j and leg j + 1
        theta = float(angles[j])
        v_max = min(cruise[j], cruise[j + 1])
        if wp < route.survey_points and holds[wp] > 0:
            corner_v[j] = 0.0
        elif theta < MIN_TURN_DEG:
            corner_v[j] = v_max
        elif not flight.curved_turns or theta >= 180.0 - MIN_TURN_DEG:
            corner_v[j] = v_max * max(0.0, math.cos(math.radians(theta)))
        else:
            half = math.radians(theta) / 2
            r_fit = 0.5 * min(lengths[j], lengths[j + 1]) / math.tan(half)
            v = max(MIN_TURN_SPEED_MPS, min(v_max, math.sqrt(g_tan * r_fit)))
            r = min(r_fit, v**2 / g_tan)
            corner_v[j] = v
            arc_len[j] = r * math.radians(theta)
            cut[j] = r * math.tan(half)
    straight = lengths.copy()
    straight[:-1] -= cut
    straight[1:] -= cut
    return angles, corner_v, arc_len, np.maximum(straight, 0.0)


def _pass_speeds(
    corner_v: FloatArray, straight: FloatArray, flight: FlightSection
) -> tuple[FloatArray, FloatArray]:
    """Entry and exit speed of each leg, from rest to rest, made reachable on its straight part.

    A forward pass caps each exit speed at what accelerating from the entry speed reaches, a backward
    pass each entry speed at what braking to the exit speed allows.
    """
    n = len(straight)
    v_in = np.concatenate([[0.0], corner_v])
    v_out = np.concatenate([corner_v, [0.0]])
    for i in range(n):
        v_out[i] = min(v_out[i], math.sqrt(v_in[i] ** 2 + 2 * flight.accel_mps2 * straight[i]))
        if i + 1 < n:
            v_in[i + 1] = v_out[i]
    for i in range(n - 1, -1, -1):
        v_in[i] = min(v_in[i], math.sqrt(v_out[i] ** 2 + 2 * flight.decel_mps2 * straight[i]))
        if i > 0:
            v_out[i - 1] = v_in[i]
    return v_in, v_out


@dataclass
class _Timeline:
    """What flying the legs takes: phase times by part of the mission, speed phases and turn arcs."""

    survey_s: float = 0.0
    return_s: float = 0.0
    approach_s: float = 0.0
    #: ``(track x, track y, duration, v0, v1)`` of each straight speed phase
    phases: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    #: ``(speed, duration)`` of each curved turn
    arcs: list[tuple[float, float]] = field(default_factory=list)


def _timeline(
    route: _Route,
    cruise: FloatArray,
    straight: FloatArray,
    arc_len: FloatArray,
    speeds: tuple[FloatArray, FloatArray],
    flight: FlightSection,
) -> _Timeline:
    """Fly each leg's speed profile and the turn arc after it; each leg's time goes to its part."""
    v_in, v_out = speeds
    n = len(straight)
    out = _Timeline()
    for i in range(n):
        t_leg = 0.0
        for dur, a, b in _profile(
            straight[i], v_in[i], v_out[i], cruise[i], flight.accel_mps2, flight.decel_mps2
        ):
            t_leg += dur
            out.phases.append((float(route.tracks[i, 0]), float(route.tracks[i, 1]), dur, a, b))
        if i < n - 1 and arc_len[i] > 0:
            v = max(v_out[i], MIN_TURN_SPEED_MPS)
            t_arc = arc_len[i] / v
            t_leg += t_arc
            out.arcs.append((v, t_arc))
        if route.ends[i] == route.survey_points:
            out.return_s += t_leg
        elif route.ends[i] == route.first:
            out.approach_s += t_leg
        else:
            out.survey_s += t_leg
    return out


def _energy_wh(
    power: PowerModel,
    wind: FloatArray,
    flown: _Timeline,
    hold_s: float,
    climb_s: float,
    descent_s: float,
    flight: FlightSection,
) -> float:
    """Energy of the straight phases, the turn arcs, the holds (hovering in the wind), climb and descent."""
    energy = _phases_energy_wh(power, wind, flown.phases)
    if flown.arcs:
        v_arc, t_arc = np.array(flown.arcs).T
        energy += float(np.asarray(power.power_w(v_arc)) @ t_arc) / 3600.0
    hover_w = float(power.power_w(float(np.hypot(*wind))))
    energy += energy_wh(hover_w, hold_s)
    energy += energy_wh(power.climb_power_w(flight.mass_kg, flight.climb_mps), climb_s)
    energy += energy_wh(power.hover_power_w, descent_s)
    return energy


def fly(
    xy: FloatArray,
    hold_s: FloatArray,
    altitude_m: float,
    airspeed_mps: float,
    flight: FlightSection,
    *,
    launch_xy: FloatArray | tuple[float, float] | None = None,
) -> FlightReport:
    """Time and energy of a mission that takes off, visits every waypoint and returns to land.

    The steps: the legs (:func:`_route`), the corners between them (:func:`_corners`), the speed each leg
    is entered and left at (:func:`_pass_speeds`), the speed profiles and arcs flown (:func:`_timeline`),
    then the energy of it all with the holds, the climb and the descent (:func:`_energy_wh`).

    Args:
        xy: ``float64[M, 2]`` waypoints in metres, ``(x east, y north)``; the first is the launch point
            unless ``launch_xy`` is given.
        hold_s: ``float64[M]`` hover time at each waypoint.
        altitude_m: flight altitude above the launch point.
        airspeed_mps: cruise airspeed (``fleet.speed_mps``).
        flight: the flight model (``fleet.flight``).
        launch_xy: ``(x, y)`` where the drone takes off and lands, in the frame of ``xy``; it flies
            straight to ``xy[0]`` first (the approach) and back from ``xy[-1]`` at the end.

    Raises:
        ScenarioError: the cruise speed exceeds the airframe's limit, or the wind is stronger than it.
    """
    if airspeed_mps > flight.max_speed_mps + 1e-9:
        raise ScenarioError(
            f"fleet.speed_mps: {airspeed_mps:g} m/s exceeds the airframe's max_speed_mps "
            f"{flight.max_speed_mps:g} m/s (fleet.flight, airframe {flight.airframe})"
        )
    route = _route(xy, hold_s, launch_xy)
    power = flight.power_model()
    wind = wind_vector(flight)
    cruise = np.array([ground_speed(t, airspeed_mps, wind) for t in route.tracks])
    angles, corner_v, arc_len, straight = _corners(route, cruise, flight)
    flown = _timeline(route, cruise, straight, arc_len, _pass_speeds(corner_v, straight, flight), flight)

    hold_s_total = float(route.holds.sum())
    survey_s = flown.survey_s + hold_s_total
    climb_s = altitude_m / flight.climb_mps
    descent_s = altitude_m / flight.descent_mps
    energy = _energy_wh(power, wind, flown, hold_s_total, climb_s, descent_s, flight)
    # corners at survey waypoints 1 .. M - 2 (not where the approach meets the first waypoint)
    corners = route.ends[: max(0, len(route.lengths) - 1)]
    interior = (corners > route.first) & (corners <= route.survey_points - 2)
    return FlightReport(
        time_s=float(climb_s + flown.approach_s + survey_s + flown.return_s + descent_s),
        energy_wh=float(energy),
        distance_m=float(straight.sum() + arc_len.sum()),
        turns=int((angles[interior] >= MIN_TURN_DEG).sum()),
        stops=int((corner_v[interior] <= 1e-9).sum()),
        climb_s=climb_s,
        survey_s=float(survey_s),
        return_s=float(flown.return_s),
        descent_s=descent_s,
        battery_wh=flight.battery_wh,
        usable_wh=flight.usable_wh,
        approach_s=float(flown.approach_s),
    )


def shortest_sortie(
    distance_m: float, altitude_m: float, airspeed_mps: float, flight: FlightSection
) -> FlightReport:
    """The least a sortie costs: climb, fly ``distance_m`` out to the nearest field cell and back, land."""
    xy = np.array([[0.0, 0.0], [max(distance_m, 0.0), 0.0]]) if distance_m > 0 else np.zeros((1, 2))
    return fly(xy, np.zeros(xy.shape[0]), altitude_m, airspeed_mps, flight)


def check_battery(distance_m: float, altitude_m: float, airspeed_mps: float, flight: FlightSection) -> None:
    """Refuse a battery that cannot fly even the shortest sortie (see :func:`shortest_sortie`).

    Raises:
        ScenarioError: naming the usable energy (battery less reserve) and what the sortie needs.
    """
    need = shortest_sortie(distance_m, altitude_m, airspeed_mps, flight)
    if need.energy_wh > flight.usable_wh:
        raise ScenarioError(
            f"fleet.flight.battery_wh: {flight.battery_wh:g} Wh less the {100 * flight.reserve_fraction:g} % "
            f"reserve leaves {flight.usable_wh:.2f} Wh, less than the {need.energy_wh:.2f} Wh needed to "
            f"climb to {altitude_m:g} m, fly to the nearest field cell {distance_m:.0f} m away and back, "
            "and land"
        )
