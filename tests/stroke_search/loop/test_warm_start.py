"""Where a new study starts: a directory's own table for the target, else its neighbours."""

import json
import shutil

import pytest
from helpers import trial_params

from batter.strokes.table import DEFAULT_DIR, load
from stroke_search.loop.hand import HAND_DIR
from stroke_search.loop.warm_start import neighbours, warm_tables

SOME = ("search_center", "search_y+0.35", "search_y-0.80")


@pytest.fixture
def folder(tmp_path):
    """Three shipped tables (targets 0, +0.35, -0.8) and a hand-tuned one with no search
    parameters, which starts nothing."""
    d = tmp_path / "set"
    d.mkdir()
    for name in SOME:
        shutil.copy(DEFAULT_DIR / f"{name}.json", d)
    shutil.copy(HAND_DIR / "hand_left.json", d)
    return d


def names(tables):
    return [t.name for t in tables]


def test_the_neighbours_are_the_nearest_targets_below_and_above(folder):
    assert names(neighbours(folder, 0.17)) == ["search_center", "search_y+0.35"]
    assert names(neighbours(folder, -0.17)) == ["search_y-0.80", "search_center"]
    # Beyond every target there is one side only; a table's own target is no neighbour.
    assert names(neighbours(folder, 0.9)) == ["search_y+0.35"]
    assert names(neighbours(folder, -0.85)) == ["search_y-0.80"]
    # A table aimed at exactly the target, whatever its name, is the target's own.
    assert names(neighbours(folder, 0.0)) == ["search_center"]


def test_of_tables_aimed_alike_the_cheapest_is_taken_on_either_side(folder):
    """A run's top five share one target: each side takes its best, not its first by name."""
    import dataclasses

    from batter.strokes.table import save

    for name, cost in (("search_center_2", 0.01), ("search_center_3", 9.0)):
        t = dataclasses.replace(load(folder / "search_center.json"), name=name)
        save(dataclasses.replace(t, cost={**t.cost, "total": cost}), folder / f"{name}.json")
    assert names(neighbours(folder, 0.17)) == ["search_center_2", "search_y+0.35"]
    assert names(neighbours(folder, -0.17)) == ["search_y-0.80", "search_center_2"]


def test_a_table_without_search_parameters_of_this_space_is_no_neighbour(folder):
    import dataclasses

    from batter.strokes.table import save

    t = load(folder / "search_y+0.35.json")
    alien = {**t.provenance, "params": {"angle": 1.0}}
    save(dataclasses.replace(t, provenance=alien), folder / "search_y+0.35.json")
    assert names(neighbours(folder, 0.17)) == ["search_center"]
    for name in SOME:
        (folder / f"{name}.json").unlink()
    assert neighbours(folder, 0.5) == []  # only hand_left is left, aimed nowhere searched


def test_a_directory_gives_its_own_table_first_and_neighbours_only_without_one(folder):
    notes: list[str] = []
    own = warm_tables("center", 0.0, [folder], notes)
    assert names(own) == ["search_center"] and notes == []
    near = warm_tables("y+0.17", 0.17, [folder], notes)
    assert names(near) == ["search_center", "search_y+0.35"]
    assert notes == [
        f"y+0.17: no search_y+0.17.json in {folder}; from it: search_center and search_y+0.35"
    ]
    # A table aimed at the target under another name is its own: no note.
    left = warm_tables("y+0.00", 0.0, [folder], notes)
    assert names(left) == ["search_center"] and len(notes) == 1
    warm_tables("y+0.90", 0.9, [folder], notes)
    assert notes[-1].endswith("from it: search_y+0.35")
    # The default (not named by the user) says nothing; a file is taken as it is.
    quiet: list[str] = []
    f = folder / "search_y-0.80.json"
    got = warm_tables("y+0.17", 0.17, [folder, f], quiet, named=False)
    assert names(got) == ["search_center", "search_y+0.35", "search_y-0.80"] and quiet == []


def test_a_malformed_table_in_a_warm_start_folder_is_one_error(folder):
    from batter.base.errors import BatterError

    data = json.loads((folder / "search_center.json").read_text())
    data["crossings"] = "none"
    (folder / "search_center.json").write_text(json.dumps(data))
    with pytest.raises(BatterError):
        neighbours(folder, 0.17)


@pytest.mark.slow
def test_a_target_with_no_table_starts_from_its_neighbours_parameters(tmp_path, folder):
    """End to end: the study's first two trials are the neighbours' parameters."""
    from stroke_search.commands.search import main
    from stroke_search.loop.search import warm_start_params

    out = tmp_path / "run"
    args = ["--target", "0.17", "--trials", "3", "--rollouts", "2", "--batch", "3"]
    assert main([*args, "--warm-start", str(folder), "--out", str(out), "--quiet"]) == 0
    study = json.loads((out / "summary.json").read_text())["study"]
    first = [p for _, _, p in trial_params(out, study)[:2]]
    want = [warm_start_params(load(folder / f"{n}.json")) for n in SOME[:2]]
    assert first == [pytest.approx(w) for w in want]
