"""``fleet.flight`` in a scenario: presets, overrides, bad keys, and digests of scenarios without it."""

from __future__ import annotations

import pytest

from farmcover.config import scenario_from_dict
from farmcover.errors import ScenarioError

BASE = {"field": {"grid": {"rows": 4, "cols": 5}}}


def test_unset_flight_leaves_the_digest_unchanged() -> None:
    plain = scenario_from_dict(BASE)
    assert plain.fleet.flight is None
    assert "flight" not in plain.model_dump(mode="json")["fleet"]
    with_flight = scenario_from_dict({**BASE, "fleet": {"flight": {"airframe": "m350"}}})
    assert with_flight.digest() != plain.digest()


def test_preset_and_override_from_yaml_keys() -> None:
    sc = scenario_from_dict({**BASE, "fleet": {"flight": {"airframe": "m350", "reserve_fraction": 0.3}}})
    f = sc.fleet.flight
    assert f is not None
    assert f.battery_wh == 526.4
    assert f.usable_wh == pytest.approx(526.4 * 0.7)
    empty = scenario_from_dict({**BASE, "fleet": {"flight": {}}})
    assert empty.fleet.flight is not None and empty.fleet.flight.airframe == "mavic3m"


@pytest.mark.parametrize(
    ("flight", "message"),
    [
        ({"airframe": "phantom"}, "fleet.flight.airframe"),
        ({"battery_wh": -5}, "fleet.flight.battery_wh"),
        ({"reserve_fraction": 1.0}, "fleet.flight.reserve_fraction"),
        ({"wings": 2}, "fleet.flight.wings"),
    ],
)
def test_bad_flight_keys_name_the_key(flight: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict({**BASE, "fleet": {"flight": flight}})
