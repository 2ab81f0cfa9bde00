"""``farmcover plan``: missions from the planners, re-read from disk; one-line errors for bad input."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import shapely

from farmcover.cli.app import main
from farmcover.config import load_scenario
from farmcover.export.planning import plan_missions, plan_paths
from farmcover.field import build_grid
from farmcover.sim.actions import RIGHT, STAY

ANCHORED = """
name: anchored field
field:
  grid: {rows: 7, cols: 6, blocked: [[3, 2], [3, 3]], origin_lonlat: [5.66, 51.99]}
cell: {size_m: 10}
fleet: {count: 2, speed_mps: 5, altitude_m: 40}
"""


@pytest.fixture
def anchored(tmp_path: Path) -> Path:
    p = tmp_path / "anchored.yaml"
    p.write_text(ANCHORED)
    return p


def _cells_flown(grid, plan_file: Path) -> set[tuple[int, int]]:
    """Every cell on the legs of a re-read .plan (waypoint to waypoint, axis-aligned legs)."""
    items = json.loads(plan_file.read_text())["mission"]["items"]
    lat = np.array([i["params"][4] for i in items if i["command"] == 16])
    lon = np.array([i["params"][5] for i in items if i["command"] == 16])
    rows, cols = grid.lonlat_to_cell(lon, lat)
    cells = {(int(rows[0]), int(cols[0]))}
    pts = list(zip(rows.tolist(), cols.tolist(), strict=True))
    for (r0, c0), (r1, c1) in itertools.pairwise(pts):
        assert r0 == r1 or c0 == c1, "legs are straight runs along rows or columns"
        for r in range(min(r0, r1), max(r0, r1) + 1):
            for c in range(min(c0, c1), max(c0, c1) + 1):
                cells.add((r, c))
    return cells


def test_plan_writes_missions_that_cover_the_field(anchored: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "missions"
    assert main(["plan", str(anchored), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "partition-stc (shadow-free plan), 5 m/s" in text
    assert "drone_0" in text and "drone_1" in text and "coverage 100.0 %" in text
    stem = "anchored_field"
    expected = {
        f"{stem}_drone{i}.{e}" for i in (0, 1) for e in ("plan", "waypoints", "kml", "geojson", "csv")
    }
    expected |= {f"{stem}.{e}" for e in ("kml", "geojson", "csv", "png")}
    assert {p.name for p in out.iterdir()} == expected
    grid = build_grid(load_scenario(anchored))
    flown = set().union(*(_cells_flown(grid, out / f"{stem}_drone{i}.plan") for i in (0, 1)))
    assert flown == {(int(r), int(c)) for r, c in np.argwhere(grid.free)}  # 40 free cells, all flown over
    assert len(flown) == 40
    for i in (0, 1):
        items = json.loads((out / f"{stem}_drone{i}.plan").read_text())["mission"]["items"]
        assert items[1]["params"][1] == 5 and {it["Altitude"] for it in items if "Altitude" in it} == {40}


def test_plan_json_summary_and_format_choice(anchored: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "m"
    args = ["plan", str(anchored), "--out", str(out), "--format", "wpl", "--json", "--altitude-step", "5"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [d["altitude_m"] for d in summary["drones"]] == [40.0, 45.0]
    rows = (out / "anchored_field_drone1.waypoints").read_text().splitlines()
    assert {r.split("\t")[10] for r in rows[2:] if r.split("\t")[3] == "16"} == {"45.000000"}
    assert (
        summary["planner"] == "partition-stc" and summary["mode"] == "static" and summary["coverage"] == 1.0
    )
    assert [d["drone"] for d in summary["drones"]] == [0, 1]
    # two drones, 40 free cells, start cells included: 38 moves between them, 10 m each
    assert sum(d["length_m"] for d in summary["drones"]) >= 380
    assert sorted(Path(f).name for f in summary["files"]) == [
        "anchored_field_drone0.waypoints",
        "anchored_field_drone1.waypoints",
    ]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--format", "plan,shp"], "--format: unknown format 'shp'"),
        (["--planner", "teleport"], "--planner: unknown planner 'teleport'"),
        (["--firmware", "betaflight"], "--firmware: unknown firmware 'betaflight'"),
        (["--altitude-step", "-5"], "--altitude-step: must be 0 or more metres (got -5)"),
        (["--policy", "p.zip", "--planner", "stc"], "give either --policy PATH or --planner NAME, not both"),
        (["--trust-model"], "--trust-model is only read with --policy PATH"),
    ],
)
def test_bad_options_are_one_line_errors(anchored: Path, tmp_path: Path, capsys, args, message) -> None:
    out = tmp_path / "never"
    assert main(["plan", str(anchored), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]
    assert not out.exists() or not any(out.iterdir())


def test_grid_without_anchor_is_refused(scenarios_dir: Path, tmp_path: Path, capsys) -> None:
    assert main(["plan", str(scenarios_dir / "study_6x6_static.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "study_6x6_static: the grid has no geographic reference" in err and "origin_lonlat" in err


def test_out_is_a_file(anchored: Path, tmp_path: Path, capsys) -> None:
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["plan", str(anchored), "--out", str(f)]) == 2
    assert "--out must be a folder, but it is a file" in capsys.readouterr().err


class _WaitThenRight:
    """A policy that stays for two steps, then moves every drone right until the episode ends."""

    name = "wait-then-right"

    def reset(self, sim, env_ids=None) -> None:
        self.t = 0

    def act(self, sim) -> np.ndarray:
        self.t += 1
        return np.full((sim.B, sim.k), STAY if self.t <= 2 else RIGHT, dtype=np.int64)


def test_rollout_records_waits_as_holds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import farmcover.planners as planners

    p = tmp_path / "line.yaml"
    p.write_text(
        "name: line\nfield: {grid: {rows: 1, cols: 5, origin_lonlat: [5.66, 51.99]}}\ncell: {size_m: 10}\n"
        "fleet: {count: 1, speed_mps: 5, start: [[0, 0]]}\nepisode: {max_steps: 20}\n"
    )
    monkeypatch.setattr(planners, "get_planner", lambda name, **kw: _WaitThenRight())
    monkeypatch.setattr(planners, "check_planner", lambda name, key=None, **kw: name)
    sc = load_scenario(p)
    grid = build_grid(sc)
    planned = plan_paths(sc, grid, "wait-then-right", seed=3)
    assert planned.mode == "rollout" and planned.coverage == 1.0
    # start, two waits, four moves right: the episode ends when the last cell is covered
    assert planned.paths[0].tolist() == [[0, 0], [0, 0], [0, 0], [0, 1], [0, 2], [0, 3], [0, 4]]
    missions, _ = plan_missions(sc, grid, "wait-then-right", seed=3)
    m = missions.missions[0]
    assert m.cells.tolist() == [[0, 0], [0, 4]]
    assert m.hold_s.tolist() == [4.0, 0.0]  # two steps of 10 m / 5 m/s
    assert m.est_time_s == pytest.approx(80 / 5 + 4.0)


def test_real_field_waypoints_inside_field_plus_one_cell(scenarios_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario(scenarios_dir / "two_drones.yaml")
    grid = build_grid(sc)
    missions, planned = plan_missions(sc, grid)
    assert planned.coverage == 1.0
    out = tmp_path / "o"
    assert (
        main(["plan", str(scenarios_dir / "two_drones.yaml"), "--out", str(out), "--format", "plan,geojson"])
        == 0
    )
    allowed = grid.outline_m().buffer(grid.cell_size_m, join_style="mitre")
    for i in range(sc.fleet.count):
        items = json.loads((out / f"two_drones_drone{i}.plan").read_text())["mission"]["items"]
        lat = np.array([it["params"][4] for it in items if it["command"] in (16, 22)])
        lon = np.array([it["params"][5] for it in items if it["command"] in (16, 22)])
        x, y = grid.lonlat_to_xy(lon, lat)
        assert shapely.contains_xy(allowed, x, y).all()
        assert len(items) == missions.missions[i].n_waypoints + 3
    feats = json.loads((out / "two_drones.geojson").read_text())["features"]
    assert [f["properties"]["kind"] for f in feats] == ["field", "mission", "mission"]


def test_field_with_holes_fence_and_waypoints(shared_data: Path, tmp_path: Path) -> None:
    """A real ISOXML field with three holes: no waypoint in a hole, every waypoint inside field + one cell."""
    scenario = tmp_path / "holes.yaml"
    taskdata = shared_data / "fields" / "isoxml" / "isoxmldotnet-generated-with-holes" / "TASKDATA.XML"
    scenario.write_text(
        f"name: holes\nfield: {{path: {taskdata}, feature: 1}}\ncell: {{size_m: 15}}\nfleet: {{count: 3}}\n"
    )
    sc = load_scenario(scenario)
    grid = build_grid(sc)
    field = grid.outline_m()
    assert len(list(field.interiors)) == 3
    out = tmp_path / "o"
    assert main(["plan", str(scenario), "--out", str(out), "--format", "plan"]) == 0
    allowed = field.buffer(grid.cell_size_m, join_style="mitre")
    holes = shapely.union_all([shapely.Polygon(h) for h in field.interiors])
    for i in range(3):
        doc = json.loads((out / f"holes_drone{i}.plan").read_text())
        pts = np.array([it["params"][4:6] for it in doc["mission"]["items"] if it["command"] == 16])
        x, y = grid.lonlat_to_xy(pts[:, 1], pts[:, 0])
        assert shapely.contains_xy(allowed, x, y).all()
        assert not shapely.intersects_xy(holes, x, y).any()
        assert not shapely.LineString(np.column_stack([x, y])).intersects(holes)  # no leg crosses a hole
        fence = doc["geoFence"]["polygons"]
        assert [p["inclusion"] for p in fence].count(True) == 1
        assert [p["inclusion"] for p in fence].count(False) == 3  # the holes are wider than two cells


SHADOWED = """
name: shadowed
field:
  grid: {rows: 8, cols: 9, blocked: [[3, 2], [3, 3]], origin_lonlat: [5.66, 51.99]}
cell: {size_m: 10}
fleet: {count: 2, speed_mps: 5}
clouds: {model: grid, count: 4}
"""


def test_rolled_out_planner_plays_the_evaluated_episode(tmp_path: Path) -> None:
    """The frontier mission replays exactly the episode ``farmcover evaluate --seed 4`` scores first."""
    from farmcover.evaluate.rollout import rollout
    from farmcover.planners import get_planner

    p = tmp_path / "shadowed.yaml"
    p.write_text(SHADOWED)
    sc = load_scenario(p)
    grid = build_grid(sc)
    planned = plan_paths(sc, grid, "frontier", seed=4)
    (episode,) = rollout(sc, get_planner("frontier"), 1, seed=4, grid=grid)
    assert planned.mode == "rollout"
    assert planned.coverage == episode.coverage
    assert planned.info["steps"] == episode.steps
    for path in planned.paths:
        assert (np.abs(np.diff(path, axis=0)).sum(axis=1) <= 1).all()
        assert grid.free[path[:, 0], path[:, 1]].all()
    missions, _ = plan_missions(sc, grid, "frontier", seed=4)
    for m, path in zip(missions.missions, planned.paths, strict=True):
        # every recorded step is flown or held: moves × step time + holds = steps × step time
        assert m.length_m / 10 + m.hold_s.sum() / 2 == pytest.approx(len(path) - 1)


def test_a_trained_policy_flies_the_episode_evaluate_scores(
    scenarios_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``farmcover plan --policy`` flies one episode of the policy: the one ``evaluate --policy`` plays."""
    from farmcover.evaluate.rollout import rollout
    from farmcover.train import LearnedPolicy

    scenario = scenarios_dir / "two_drones.yaml"
    model = scenarios_dir.parent / "policies" / "two_drones" / "model.zip"
    out = tmp_path / "missions"
    assert (
        main(["plan", str(scenario), "--policy", str(model), "--out", str(out), "--seed", "3", "--json"]) == 0
    )
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["planner"] == f"policy {model}" and summary["mode"] == "rollout" and summary["seed"] == 3
    sc = load_scenario(scenario)
    policy = LearnedPolicy.from_file(sc, model, deterministic=sc.evaluation.deterministic)
    (episode,) = rollout(sc, policy, 1, seed=3, batch=1)
    assert summary["coverage"] == round(episode.coverage, 4)
    # one QGroundControl mission per drone
    assert len([p for p in out.iterdir() if p.suffix == ".plan"]) == sc.fleet.count


def test_missing_out_is_a_usage_error(anchored: Path, capsys) -> None:
    assert main(["plan", str(anchored)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: Missing option '--out'."]


def test_a_field_file_is_planned_as_is(shared_data: Path, tmp_path: Path, capsys) -> None:
    # an agronomist's file straight to missions: the KML polygon of QGroundControl's own import test
    kml = shared_data / "fields" / "kml" / "qgc-polygon-area-test.kml"
    args = ["plan", str(kml), "--drones", "2", "--cell-size", "5", "--out", str(tmp_path / "m"), "--json"]
    code = main(args)
    out = capsys.readouterr().out
    assert code == 0
    summary = json.loads(out)
    assert summary["coverage"] == 1.0 and len(summary["drones"]) == 2
    from farmcover.cli.plan import _scenario_of

    grid = build_grid(_scenario_of(kml, 2, 5.0, None))  # what the command planned
    cells: set[tuple[int, int]] = set()
    for i in range(2):
        cells |= _cells_flown(grid, tmp_path / "m" / f"qgc-polygon-area-test_drone{i}.plan")
    free = {tuple(c) for c in np.argwhere(grid.free).tolist()}
    assert free <= cells  # every cell to image is flown over
    # the options that belong to a field file are refused with a scenario, and a missing file is named
    yaml = Path(__file__).resolve().parents[2] / "scenarios" / "two_drones.yaml"
    assert main(["plan", str(yaml), "--drones", "2", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--drones: only with a field file as SCENARIO" in err and err.count("\n") == 1
    assert main(["plan", str(tmp_path / "none.geojson"), "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'none.geojson'}: field file not found"
    assert not (tmp_path / "x").exists()
