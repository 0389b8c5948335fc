"""Mixing stroke sources for a game: later tables replace earlier ones, clashes name files,
and a table at another rest pose is refused with the command that fixes it."""

import json
import shlex
import subprocess
import sys

import pytest

from batter.base.errors import BatterError
from batter.strokes.mix import load_set
from batter.strokes.table import DEFAULT_DIR, load
from stroke_search.loop.hand import HAND_DIR


def copy_table(src, dst, **changes):
    data = json.loads(src.read_text())
    data.update(changes)
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_text(json.dumps(data))
    return dst


def test_a_later_table_replaces_one_of_the_same_name(tmp_path):
    mine = copy_table(DEFAULT_DIR / "search_left.json", tmp_path / "mine" / "search_left.json")
    s = load_set([DEFAULT_DIR, mine.parent])
    by_name = {e.table.name: e.path for e in s.entries}
    assert by_name["search_left"] == mine
    assert len(s.entries) == len(list(DEFAULT_DIR.glob("*.json")))
    assert s.replaced == (f"{mine} replaces {DEFAULT_DIR / 'search_left.json'}",)


def test_a_table_its_search_judged_unplayable_plays_with_a_note(tmp_path):
    src = json.loads((DEFAULT_DIR / "search_left.json").read_text())
    verdict = {"playable": False, "problems": ["lands 1.05 m off its target"]}
    bad = copy_table(
        DEFAULT_DIR / "search_left.json",
        tmp_path / "mine" / "search_left.json",
        provenance={**src["provenance"], "verdict": verdict},
    )
    good = copy_table(
        DEFAULT_DIR / "search_right.json",
        tmp_path / "mine" / "search_right.json",
        provenance={**src["provenance"], "verdict": {"playable": True, "problems": []}},
    )
    s = load_set([DEFAULT_DIR, bad.parent])
    assert s.doubts == (
        f"{bad}: its search judged it NOT good enough to play (lands 1.05 m off its target)",
    )
    assert len(s.replaced) == 2
    assert not any(line.startswith(str(good)) for line in s.doubts)
    assert load_set([DEFAULT_DIR]).doubts == ()


def test_a_later_table_replaces_one_of_the_same_target(tmp_path):
    mine = copy_table(DEFAULT_DIR / "search_left.json", tmp_path / "my_left.json", name="my_left")
    s = load_set([DEFAULT_DIR, mine])
    names = {e.table.name for e in s.entries}
    assert "my_left" in names and "search_left" not in names
    # The other way round, the shipped one wins.
    back = load_set([mine, DEFAULT_DIR])
    assert "search_left" in {e.table.name for e in back.entries}


def test_two_tables_of_one_name_in_one_source_name_both_files(tmp_path):
    a = copy_table(DEFAULT_DIR / "search_left.json", tmp_path / "d" / "a.json")
    b = copy_table(DEFAULT_DIR / "search_left.json", tmp_path / "d" / "b.json")
    with pytest.raises(BatterError) as e:
        load_set([a.parent])
    assert str(a) in str(e.value) and str(b) in str(e.value)


def test_another_rest_pose_is_refused_with_a_command_that_fixes_it(tmp_path):
    hand = HAND_DIR / "hand_left.json"
    with pytest.raises(BatterError) as e:
        load_set([DEFAULT_DIR, hand])
    msg = str(e.value)
    assert str(hand) in msg and "HOME" in msg and "READY" in msg
    command = msg.split("Re-measure it from there: ")[1]
    args = shlex.split(command)
    assert args[0] == "batter-remeasure"
    out = tmp_path / "fixed"
    args[args.index("--out") + 1] = str(out)
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from stroke_search.entry import remeasure; sys.exit(remeasure())",
            *args[1:],
            "--rollouts",
            "4",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    fixed = out / "hand_left.json"
    assert load(fixed).provenance["remeasured"]["rollouts"] == 4
    s = load_set([DEFAULT_DIR, fixed])  # now it mixes
    assert "hand_left" in {e.table.name for e in s.entries}


def test_a_missing_source_is_one_error(tmp_path):
    with pytest.raises(BatterError, match="does not exist"):
        load_set([tmp_path / "nowhere"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(BatterError, match="no stroke tables"):
        load_set([tmp_path / "empty"])


def test_a_tables_own_words_reach_the_terminal_tamed(tmp_path):
    """A table is anyone's file: its verdict's words are shown with control characters written
    out (no line break, no escape sequence reaches the terminal) and cut short."""
    from batter.strokes.mix import SHOWN_CHARS

    src = json.loads((DEFAULT_DIR / "search_left.json").read_text())
    words = "two\nlines \x1b[31mred\r" + "x" * 10_000
    bad = copy_table(
        DEFAULT_DIR / "search_left.json",
        tmp_path / "mine" / "search_left.json",
        provenance={**src["provenance"], "verdict": {"playable": False, "problems": [words]}},
    )
    (line,) = load_set([bad.parent]).doubts
    assert "\n" not in line and "\x1b" not in line and "\r" not in line
    assert "two\\nlines \\x1b[31mred\\r" in line
    assert len(line) < len(str(bad)) + SHOWN_CHARS + 100


def test_one_stroke_under_two_names_plays_once(tmp_path):
    # A search for a new target may write another target's stroke as its best.
    twin = copy_table(
        DEFAULT_DIR / "search_left.json",
        tmp_path / "new" / "search_y+0.55.json",
        name="search_y+0.55",
        target_y=0.55,
    )
    s = load_set([DEFAULT_DIR, twin.parent])
    names = {e.table.name for e in s.entries}
    assert "search_y+0.55" in names and "search_left" not in names
    assert s.replaced == (f"{twin} replaces {DEFAULT_DIR / 'search_left.json'} (the same stroke)",)
    # In one source: the first by file name plays, and the other is named.
    both = tmp_path / "both"
    a = copy_table(DEFAULT_DIR / "search_left.json", both / "a.json")
    b = copy_table(twin, both / "b.json")
    one = load_set([both])
    assert [e.path for e in one.entries] == [a]
    assert one.replaced == (f"{b} is the same stroke as {a}: played once, as search_left",)
    # A stroke one frame longer is another stroke.
    frames = json.loads(a.read_text())["frames"]
    c = copy_table(
        a,
        tmp_path / "c" / "c.json",
        name="other",
        target_y=0.55,
        frames={**frames, "stroke": frames["stroke"] + 1},
    )
    assert len(load_set([both, c.parent]).entries) == 2
    # A twin left out still holds its name in its source: a third table of that name clashes.
    copy_table(c, both / "c.json", name="search_y+0.55")
    with pytest.raises(BatterError) as e:
        load_set([both])
    assert str(b) in str(e.value) and str(both / "c.json") in str(e.value)
