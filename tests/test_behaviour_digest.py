"""Behaviour digest: the actions of every planner and every shipped policy on every scenario, fixed seeds.

A refactor must not change what farmcover does. This test plays, for every scenario file under
``scenarios/`` and every planner (and each shipped policy on the scenario it was trained for), two seeded
episodes side by side for the first ``STEPS`` steps (``BIG_STEPS`` on a whole farm, fewer for the
``SLOW_METHODS`` on big fields), and hashes the
actions, the drones' cells and the covered cells of every step. The hashes are recorded in
``tests/data/behaviour_digest.json``; a change of behaviour shows as a changed hash, named by scenario and
method.

A new scenario, planner or policy adds cases: record them (the others are checked, not rewritten) with

    FARMCOVER_RECORD_DIGEST=new pytest tests/test_behaviour_digest.py -m slow

When a change of behaviour is intended (a better planner, a new rule), record every case again and say so
in the commit:

    FARMCOVER_RECORD_DIGEST=all pytest tests/test_behaviour_digest.py -m slow
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests" / "data" / "behaviour_digest.json"
STEPS = 16
#: fields above this many cells are played for ``BIG_STEPS`` steps only (a whole farm: seconds per step)
BIG_CELLS, BIG_STEPS = 2_000, 2
#: method → (cloud model, free cells, steps): a method whose decisions take seconds there plays only
#: ``steps`` steps on fields of that model above that many free cells (``sampled-rollout`` races up to 2048
#: sampled futures per decision under ``grid`` obstacles: on the 16×16 study grids 16 steps took 401 s and
#: 139 s, 4 steps take a quarter of that; under other models it is ``frontier-rollout``, fast)
SLOW_METHODS = {"sampled-rollout": ("grid", 100, 4)}
SEEDS = (0, 1)


def _scenarios() -> list[Path]:
    return sorted(p for p in (ROOT / "scenarios").rglob("*.yaml"))


def _digest(scenario: Path, method: str) -> str:
    from farmcover.config import load_scenario
    from farmcover.field import build_grid
    from farmcover.planners import get_planner
    from farmcover.sim import Sim

    sc = load_scenario(scenario)
    sim = Sim(sc, batch_size=len(SEEDS), grid=build_grid(sc))
    sim.reset(seeds=list(SEEDS))
    if method.startswith("policy:"):
        from farmcover.train.load import LearnedPolicy

        policy = LearnedPolicy.from_file(sc, ROOT / method.split(":", 1)[1] / "model.zip")
    else:
        policy = get_planner(method)
    policy.reset(sim)
    h = hashlib.sha256()
    steps = STEPS if sim.n_free <= BIG_CELLS else BIG_STEPS
    if method in SLOW_METHODS:
        model, cells, few = SLOW_METHODS[method]
        if sc.clouds.model == model and sim.n_free > cells:
            steps = min(steps, few)
    for _ in range(steps):
        if sim.done.all():
            break
        acts = np.asarray(policy.act(sim), dtype=np.int64)
        sim.step(acts)
        h.update(acts.tobytes())
        h.update(np.ascontiguousarray(sim.pos).tobytes())
        h.update(np.packbits(sim.covered).tobytes())
    return h.hexdigest()[:16]


def _cases() -> list[tuple[str, str]]:
    from farmcover.planners import PLANNER_NAMES

    cases = [(str(p.relative_to(ROOT)), m) for p in _scenarios() for m in PLANNER_NAMES]
    for card in sorted((ROOT / "policies").glob("*/MODEL_CARD.md")):
        line = next(ln for ln in card.read_text().splitlines() if ln.startswith("| scenario |"))
        scenario = line.split("`")[1]
        cases.append((scenario, f"policy:{card.parent.relative_to(ROOT)}"))
    return cases


@pytest.mark.slow
def test_actions_of_every_planner_and_policy_are_unchanged(shared_data: Path) -> None:
    mode = os.environ.get("FARMCOVER_RECORD_DIGEST", "")
    recorded: dict[str, str] = json.loads(RECORD.read_text()) if RECORD.is_file() and mode != "all" else {}
    measured = {f"{s} {m}": _digest(ROOT / s, m) for s, m in _cases()}
    changed = sorted(k for k in measured if k in recorded and measured[k] != recorded[k])
    assert not changed, f"behaviour changed for {len(changed)} case(s): {changed[:12]}"
    new = sorted(set(measured) - set(recorded))
    if mode in ("new", "all"):
        RECORD.write_text(json.dumps(measured, indent=1, sort_keys=True) + "\n")
        pytest.skip(f"recorded {len(new)} new digest(s) in {RECORD}, {len(measured)} in all")
    gone = sorted(set(recorded) - set(measured))
    assert not new, f"{len(new)} new case(s) not recorded ({new[:6]}): FARMCOVER_RECORD_DIGEST=new"
    assert not gone, f"{len(gone)} recorded case(s) no longer exist: {gone[:6]}"
