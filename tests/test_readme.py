"""The README's headline rows equal the model cards and the results tables they cite."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _glance_rows() -> list[list[str]]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    part = text.split("## Results at a glance", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in part.splitlines() if line.startswith("| ") and "---" not in line]
    return [[c.strip() for c in row.strip("|").split("|")] for row in rows[1:]]


def _card_row(stem: str) -> dict[str, str]:
    """The policy's own row of its card's evaluation table (keys: the table's column names)."""
    card = (REPO / "policies" / stem / "MODEL_CARD.md").read_text(encoding="utf-8")
    lines = card.splitlines()
    i = next(n for n, line in enumerate(lines) if "PPO (this policy)" in line)
    header = next(lines[j] for j in range(i, -1, -1) if lines[j].startswith(("| policy |", "| method |")))
    keys = [c.strip() for c in header.strip("|").split("|")]
    row = dict(zip(keys, [c.strip() for c in lines[i].strip("|").split("|")], strict=True))
    completion = row["completion"].replace(" %", "")
    row["completion"] = f"{float(completion) / 100 if '%' in lines[i] else float(completion):.3f}"
    return row


def _card_forecast(stem: str) -> str:
    card = (REPO / "policies" / stem / "MODEL_CARD.md").read_text(encoding="utf-8")
    return re.search(r"Forecast: `([^`]+)`", card).group(1)  # type: ignore[union-attr]


def _results_row(planner: str, forecast: str) -> list[str]:
    """The planner's first row played under ``forecast`` in the moving-obstacle tables of docs/results.md."""
    text = (REPO / "docs" / "results.md").read_text(encoding="utf-8")
    part = text.split("### Moving obstacles", 1)[1].split("\n## ", 1)[0]
    for line in part.splitlines():
        cells = [c.strip().strip("*`") for c in line.strip("|").split("|")]
        if len(cells) > 2 and cells[0].split(" [")[0] == planner and cells[1] == forecast:
            return cells
    raise AssertionError(f"docs/results.md has no moving row of {planner} under forecast {forecast}")


def test_readme_headline_rows_equal_their_sources() -> None:
    rows = _glance_rows()
    assert len(rows) >= 5
    checked = 0
    for method, forecast, mean, most, std, completion, *_ in rows:
        policy = re.search(r"policies/(\w+)", method)
        planner = re.search(r"`([a-z-]+)` planner", method)
        if policy is not None:
            card = _card_row(policy.group(1))
            assert forecast == _card_forecast(policy.group(1)), method
            assert mean == f"{float(card['steps mean']):.1f}", method
            assert most == card["max"], method
            assert std == f"{float(card['std']):.1f}", method
            assert completion == f"{float(card['completion']) * 100:.0f} %", method
            checked += 1
        elif planner is not None:
            cells = _results_row(planner.group(1), forecast)
            # method | forecast | completion | mean | min | max | std | ...
            assert mean == f"{float(cells[3]):.1f}", method
            assert most == cells[5], method
            assert std == f"{float(cells[6]):.1f}", method
            assert completion == cells[2].replace(".0 %", " %"), method
            checked += 1
    assert checked >= 4
