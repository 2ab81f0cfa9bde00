"""Where the exported paths come from: a static coverage plan, or one rolled-out episode of a planner.

* ``partition-stc`` (the default): balanced partition of the free cells into one connected region per drone,
  then STC per region (:func:`farmcover.planners.partition_stc_paths`), on the shadow-free field: the plan a
  drone flies when the shadows are unknown in advance.
* ``stc`` with one drone: :func:`farmcover.planners.stc_path` from the start cell, shadow-free.
* ``survey``: lawnmower transects (:func:`farmcover.planners.survey.survey_paths`), blind to shadows, as
  a ground station's survey is flown; its missions turn around ``fleet.flight.turnaround_m`` beyond the
  field edge between transects (:func:`farmcover.export.mission.turnaround_waypoints`), while the cell
  path stays the planner's.
* ``sweep``: the survey's transects laid out for flight time (:func:`farmcover.planners.sweep.sweep_plan`
  under the scenario's flight model), on the shadow-free field, turning on the field's edge cells.
* any other planner (``frontier``, ``stc-replan``, ...): the trajectory of each drone in one episode of the
  scenario (its clouds included) on the given seed, recorded step by step from the simulator. Steps where
  a drone waits (a shadow ahead, another drone in the way) become holds; waits after the drone's last move
  are dropped (it returns to launch instead of hovering until the episode ends).

Drones start where the simulator puts them (``fleet.start``, ``fleet.launch_lonlat`` or spread over the
field), so missions and simulated episodes agree. Every sortie takes off from and lands at
``fleet.launch_lonlat`` when it is given, else at the drone's start cell.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from farmcover.config import CloudsSection, Scenario
from farmcover.errors import ExportError, PlanningError, ScenarioError
from farmcover.export.writer import MissionSet, build_missions
from farmcover.field.grid import FieldGrid
from farmcover.flight.config import FlightSection
from farmcover.flight.kinematics import check_battery

if TYPE_CHECKING:
    from farmcover.sim.core import Sim

#: planners exported as a static, shadow-free plan (no simulation)
STATIC_PLANNERS = ("partition-stc", "stc", "survey", "sweep")


@dataclass(frozen=True, eq=False)
class PlannedPaths:
    """Per-drone cell paths and how they were made."""

    paths: list[NDArray[np.int64]]
    regions: NDArray[np.int32] | None
    planner: str
    #: "static" (shadow-free plan) or "rollout" (one simulated episode)
    mode: str
    #: fraction of free cells covered: by the plan, or in the episode (shadowed visits do not count)
    coverage: float
    info: dict[str, Any] = field(default_factory=dict)


def start_cells(scenario: Scenario, grid: FieldGrid) -> NDArray[np.int64]:
    """``int64[k, 2]``: the start cell of every drone, as the simulator places them."""
    return np.asarray(_clear_sim(scenario, grid).starts, dtype=np.int64)


def _clear_sim(scenario: Scenario, grid: FieldGrid) -> Sim:
    """A shadow-free Sim of the scenario: its start cells, passable cells and plan mask."""
    from farmcover.sim import Sim

    return Sim(scenario, batch_size=1, grid=grid, clouds=CloudsSection())


def _trim_final_waits(path: NDArray[np.int64]) -> NDArray[np.int64]:
    moved = (np.diff(path, axis=0) != 0).any(axis=1)
    last = int(np.flatnonzero(moved)[-1]) + 2 if moved.any() else 1
    return path[:last]


def _static_coverage(grid: FieldGrid, paths: list[NDArray[np.int64]]) -> float:
    seen = np.zeros(grid.shape, dtype=bool)
    for p in paths:
        seen[p[:, 0], p[:, 1]] = True
    return float((seen & grid.free).sum()) / max(grid.n_free, 1)


def rollout_paths(
    scenario: Scenario, grid: FieldGrid, planner: str, seed: int, policy: Any = None
) -> tuple[list[NDArray[np.int64]], float, int]:
    """Each drone's cells, step by step, in one episode of ``planner`` (or of ``policy``, a trained policy
    object, when given) on ``seed``.

    The episode is the one :func:`farmcover.evaluate.rollout` plays with that seed (it is played there).

    Returns:
        ``(paths, coverage, steps)``: one ``int64[T + 1, 2]`` per drone (start cell first, final waits
        trimmed), the fraction of free cells covered, and the episode length in steps.
    """
    from farmcover.evaluate import rollout
    from farmcover.planners import get_planner

    if policy is None:
        try:
            policy = get_planner(planner)
        except ModuleNotFoundError as exc:
            if not (exc.name or "").startswith("farmcover."):
                raise
            raise PlanningError(
                f"--planner: {planner!r} is not available in this version of farmcover"
            ) from None
    trace: list[NDArray[np.int64]] = []

    def record(sim: Sim, *_: Any) -> None:
        trace.append(sim.pos[0].copy())

    (episode,) = rollout(
        scenario, policy, 1, seed, batch=1, grid=grid, flight=False, on_reset=record, on_step=record
    )
    cells = np.stack(trace, axis=1)  # [k, T + 1, 2]
    paths = [_trim_final_waits(cells[i]) for i in range(cells.shape[0])]
    return paths, episode.coverage, len(trace) - 1


def plan_paths(
    scenario: Scenario, grid: FieldGrid, planner: str = "partition-stc", seed: int = 0, policy: Any = None
) -> PlannedPaths:
    """The cell path of every drone for ``planner`` (see the module docstring for each mode); with
    ``policy`` (a trained policy, :class:`farmcover.train.LearnedPolicy`) one episode of it on ``seed``,
    labelled ``planner``.

    Raises:
        PlanningError: unknown planner name (from :func:`farmcover.planners.get_planner`).
    """
    from farmcover.planners import check_planner

    if policy is not None:
        paths, coverage, steps = rollout_paths(scenario, grid, planner, seed, policy)
        return PlannedPaths(paths, None, planner, "rollout", coverage, {"steps": steps, "seed": seed})

    check_planner(planner, "--planner")
    k = scenario.fleet.count
    if planner == "survey":
        from farmcover.planners.survey import survey_paths

        sim = _clear_sim(scenario, grid)
        walks = survey_paths(sim.free, sim.starts, passable=sim.passable)
        paths = [np.asarray(p, dtype=np.int64) for p in walks]
        return PlannedPaths(paths, None, planner, "static", _static_coverage(grid, paths))
    if planner == "sweep":
        from farmcover.planners.sweep import mission_seconds, sweep_plan

        sim = _clear_sim(scenario, grid)
        plan = sweep_plan(sim.free, sim.starts, mission_seconds(grid, scenario), passable=sim.passable)
        paths = [np.asarray(p, dtype=np.int64) for p in plan.paths]
        info = {"direction": plan.direction}
        return PlannedPaths(paths, None, planner, "static", _static_coverage(grid, paths), info)
    if planner == "partition-stc" or (planner == "stc" and k == 1):
        from farmcover.planners import balanced_partition, partition_stc_paths, stc_path

        # the parts of the field joined by transit corridors (Sim.plan_mask): one walk spans them all
        sim = _clear_sim(scenario, grid)
        starts, mask = np.asarray(sim.starts, dtype=np.int64), sim.plan_mask
        if planner == "stc":
            paths = [np.asarray(stc_path(mask, (int(starts[0, 0]), int(starts[0, 1]))), dtype=np.int64)]
            regions = None
        else:
            paths = [np.asarray(p, dtype=np.int64) for p in partition_stc_paths(mask, starts)]
            regions = np.asarray(balanced_partition(mask, starts), dtype=np.int32)
            regions[~grid.free] = -1  # corridor cells are flown over, not a drone's cells to image
        return PlannedPaths(paths, regions, planner, "static", _static_coverage(grid, paths))
    if planner == "stc":
        # STC for several drones is a rollout of the stc policy on the shadow-free field
        scenario = scenario.with_updates(clouds=CloudsSection())
    paths, coverage, steps = rollout_paths(scenario, grid, planner, seed)
    return PlannedPaths(paths, None, planner, "rollout", coverage, {"steps": steps, "seed": seed})


def plan_missions(
    scenario: Scenario,
    grid: FieldGrid,
    planner: str = "partition-stc",
    seed: int = 0,
    *,
    altitude_step_m: float = 0.0,
    photo_interval_m: float | None = None,
    policy: Any = None,
) -> tuple[MissionSet, PlannedPaths]:
    """Plan (or roll out) every drone's path and turn it into missions at the scenario's altitude and speed.

    ``altitude_step_m`` raises drone ``i`` by ``i · altitude_step_m`` above the scenario's altitude;
    ``photo_interval_m`` spaces the WPML photos (default one cell, 0 for none). ``policy``: fly one episode
    of a trained policy instead (``planner`` is then its label). Missions are flown through
    ``fleet.flight`` (the ``mavic3m`` preset when unset) and split into sorties where one battery does not
    last (:func:`farmcover.flight.plan_sorties`).

    Raises:
        ExportError: the grid has no geographic anchor (checked before any planning).
        ScenarioError: the battery cannot fly even to the nearest field cell and back, or the speed or the
            wind does not suit the airframe (checked before any planning); or a part of a path lies
            beyond one battery's reach from the launch point.
    """
    if grid.crs is None:
        raise ExportError(
            f"{grid.name}: the grid has no geographic reference, so missions cannot be placed on the map; "
            "give the inline grid an 'origin_lonlat' [lon, lat] or use a field file"
        )
    flight = scenario.fleet.flight or FlightSection()
    with _in_scenario(scenario):
        check_battery(
            launch_distance_m(scenario, grid), scenario.altitude_m, scenario.fleet.speed_mps, flight
        )
    planned = plan_paths(scenario, grid, planner, seed, policy)
    with _in_scenario(scenario):
        missions = build_missions(
            grid,
            planned.paths,
            altitude_m=scenario.altitude_m,
            speed_mps=scenario.fleet.speed_mps,
            name=scenario.display_name,
            planner=planner,
            regions=planned.regions,
            altitude_step_m=altitude_step_m,
            flight=flight,
            photo_interval_m=photo_interval_m,
            launch_lonlat=scenario.fleet.launch_lonlat,
            turnaround_m=flight.turnaround_m if planner == "survey" else 0.0,
        )
    return missions, planned


@contextlib.contextmanager
def _in_scenario(scenario: Scenario) -> Iterator[None]:
    """Prefix a flight-model error with the scenario file, as scenario validation errors are."""
    try:
        yield
    except ScenarioError as exc:
        where = str(scenario.source) if scenario.source is not None else scenario.display_name
        raise ScenarioError(f"{where}: {exc}") from None


def launch_distance_m(scenario: Scenario, grid: FieldGrid) -> float:
    """Distance from ``fleet.launch_lonlat`` to the nearest free cell centre (0 without a launch point)."""
    if scenario.fleet.launch_lonlat is None or grid.crs is None or grid.n_free == 0:
        return 0.0
    x, y = grid.lonlat_to_xy(*scenario.fleet.launch_lonlat)
    rows, cols = np.nonzero(grid.free)
    cx, cy = grid.cell_to_xy(rows, cols)
    return float(np.min(np.hypot(np.asarray(cx) - float(x), np.asarray(cy) - float(y))))
