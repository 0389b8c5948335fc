"""Targets and the settings that define a study."""

import pytest

from batter.base.errors import BatterError, OutOfRange, UnknownChoice
from stroke_search.loop.config import STUDY_FIELDS, SearchConfig
from stroke_search.loop.pruning import stages
from stroke_search.loop.targets import SET_TARGETS, parse_target, parse_targets


def test_named_and_numeric_targets():
    assert parse_target("right") == ("right", -0.6)
    assert parse_target("0.8") == ("y+0.80", 0.8)
    assert parse_target("-0") == ("y+0.00", 0.0)
    with pytest.raises(BatterError, match="outside the goal"):
        parse_target("nan")
    assert [n for n, _ in parse_targets(",".join(SET_TARGETS))][:3] == ["left", "center", "right"]
    with pytest.raises(BatterError):
        parse_targets("left,")


def test_config_bounds_are_one_error_naming_the_setting():
    with pytest.raises(OutOfRange, match="rollouts"):
        SearchConfig("left", 0.6, 10, rollouts=10**9)
    with pytest.raises(OutOfRange, match="seed"):
        SearchConfig("left", 0.6, 10, seed=2**32)
    with pytest.raises(OutOfRange):
        SearchConfig("left", 0.6, True)  # a bool is no trial count
    with pytest.raises(UnknownChoice) as e:
        SearchConfig("left", 0.6, 10, noise="loud")
    assert "default" in e.value.choices


def shipped_point():
    from batter.strokes.table import DEFAULT_DIR, load
    from stroke_search.loop.search import warm_start_params

    return warm_start_params(load(DEFAULT_DIR / "search_left.json"))


def test_a_config_round_trips_and_names_its_conflicts():
    a = SearchConfig("left", 0.6, 10, rollouts=8, warm_start=(shipped_point(),))
    b = SearchConfig.from_json(a.to_json(), "test")
    assert a == b and a.study_name == b.study_name
    c = SearchConfig("left", 0.6, 99, rollouts=16, noise="high")
    names = [k for k, _, _ in a.conflicts(c)]
    assert names == ["rollouts", "noise", "warm_start"]  # the trial budget may change
    assert set(names) <= set(STUDY_FIELDS)


def test_stages_are_a_quarter_a_half_then_all():
    assert stages(32, "halving") == [8, 16, 32]
    assert stages(64, "wilcoxon") == [16, 32, 64]
    assert stages(32, "none") == [32]
    assert stages(12, "halving") == [12]  # too few to split


def test_a_storage_password_is_never_written_down():
    from stroke_search.loop.study import public_url

    url = "postgresql+psycopg://batter:p%40ss-SECRET@db-host:5432/batter?sslmode=require"
    assert public_url(url) == "postgresql+psycopg://batter@db-host:5432/batter?sslmode=require"
    for same in ("sqlite:///runs/a.db", "postgresql://batter@db-host/batter", "not a url"):
        assert public_url(same) == same
    given = SearchConfig("left", 0.6, 10, storage=url)
    assert "SECRET" not in str(given.to_json())
    # A resume that gives the URL with its password agrees with the config written without it.
    written = SearchConfig("left", 0.6, 10, storage=given.to_json()["storage"])
    assert given.conflicts(written) == []
    assert written.conflicts(SearchConfig("left", 0.6, 10, storage="sqlite:///b.db"))


@pytest.mark.parametrize(
    "change, why",
    [
        ({"colour": "red"}, "unknown field 'colour'"),
        ({"warm_start": [{"direction": 1e9}]}, "records no search parameters"),
        ("far", "is not a number within"),
        ({"warm_start": {"a": 1}}, "not a readable search config"),
    ],
)
def test_a_config_read_back_is_checked_like_any_input(change, why):
    """An unknown field, or a warm start outside the search's space, was taken as it was."""
    data = SearchConfig("left", 0.6, 10, warm_start=(shipped_point(),)).to_json()
    if change == "far":
        data["warm_start"][0]["direction"] = 1e9
    else:
        data.update(change)
    with pytest.raises(BatterError, match=why):
        SearchConfig.from_json(data, "config.json")
