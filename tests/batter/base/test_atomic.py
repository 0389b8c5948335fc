"""Every writer's file-system behaviour: devices, links, modes, litter, races and errors."""

import errno
import json
import os
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import flat

from batter.base import atomic
from batter.base.atomic import (
    Replacement,
    check_output,
    clean_litter,
    replacing,
    save_figure,
    save_npz,
    write_json,
    write_text,
)
from batter.base.errors import BatterError
from batter.base.htmlpage import write_page
from batter.play.trace import COLUMNS, TraceWriter
from batter.strokes.table import load, save
from batter.world.game import StepRecord


def litter(d: Path) -> list[Path]:
    return sorted(p for p in d.iterdir() if ".tmp" in p.name)


def record(t: float = 0.0) -> StepRecord:
    return StepRecord(
        t=t,
        ball=np.zeros(3),
        goalie_centre_y=np.zeros(3),
        q=np.zeros(6),
        state="waiting",
        score=0.0,
    )


def write_trace(path: Path, rows: int = 3) -> None:
    with TraceWriter(path) as w:
        for k in range(rows):
            w(record(k * 0.02))


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# Special files and links


def test_a_trace_to_dev_null_leaves_it_a_device():
    before = os.stat("/dev/null")
    write_trace(Path("/dev/null"))
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_every_writer_leaves_dev_null_a_device():
    write_text("/dev/null", "x")
    write_json("/dev/null", {"a": 1})
    save_npz("/dev/null", a=np.arange(3))
    save(flat(0.0), Path("/dev/null"))
    write_page(Path("/dev/null"), "t", "b")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not list(Path("/dev").glob(".null.*"))


def test_a_fifo_is_written_in_place(tmp_path):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    write_json(fifo, {"a": 1})
    reader.join(10)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert json.loads(got[0]) == {"a": 1}
    assert litter(tmp_path) == []


def test_a_symlinked_trace_is_written_through(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "trace.csv"
    target.write_text("old\n")
    link = tmp_path / "t.csv"
    link.symlink_to(target)
    write_trace(link, rows=2)
    assert link.is_symlink() and os.readlink(link) == str(target)
    rows = target.read_text().splitlines()
    assert rows[0] == ",".join(COLUMNS) and len(rows) == 3
    assert litter(tmp_path) == [] and litter(tmp_path / "real") == []


def test_a_dangling_link_gets_its_target(tmp_path):
    link = tmp_path / "a.json"
    link.symlink_to(tmp_path / "b.json")
    write_json(link, [1])
    assert link.is_symlink() and json.loads((tmp_path / "b.json").read_text()) == [1]


# Modes


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1])
    return fig


def _gif(path: Path) -> None:
    from batter.world.render import write_animation

    write_animation([np.zeros((4, 4, 3), dtype=np.uint8)] * 2, path, fps=10)


WRITERS = {
    "table.json": lambda p: save(flat(0.0), p),
    "summary.json": lambda p: write_json(p, {"a": 1}),
    "figure.png": lambda p: save_figure(_figure(), p),
    "trace.csv": write_trace,
    "film.gif": _gif,
    "index.html": lambda p: write_page(p, "t", "<p>b</p>"),
    "steps.npz": lambda p: save_npz(p, a=np.arange(3)),
}


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
@pytest.mark.parametrize("name", sorted(WRITERS))
def test_new_files_follow_the_umask(tmp_path, umask, mask, mode, name):
    umask(mask)
    assert atomic.umask() == mask
    p = tmp_path / name
    WRITERS[name](p)
    assert stat.S_IMODE(os.stat(p).st_mode) == mode
    assert litter(tmp_path) == []


def test_a_replaced_file_keeps_its_mode(tmp_path, umask):
    p = tmp_path / "a.json"
    p.write_text("{}")
    p.chmod(0o640)
    umask(0o000)
    write_json(p, [1])
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o640 and json.loads(p.read_text()) == [1]


def test_the_umask_is_read_without_changing_it(umask):
    umask(0o027)
    assert atomic.umask() == 0o027 and os.umask(0o027) == 0o027


# Unique temporaries and races


def test_two_writers_of_one_page_never_tear_it(tmp_path):
    page = tmp_path / "index.html"
    bodies = [f"<p>{k}</p>" * 200_000 for k in range(2)]  # 1.6 MB each
    expected = set()
    for k, body in enumerate(bodies):
        write_page(page, f"w{k}", body)
        expected.add(page.read_text())
    torn: list[int] = []
    failed: list[BaseException] = []
    stop = threading.Event()

    def writer(k: int) -> None:
        try:
            for _ in range(15):
                write_page(page, f"w{k}", bodies[k])
        except BaseException as e:
            failed.append(e)

    def reader() -> None:
        while not stop.is_set():
            if page.read_text() not in expected:
                torn.append(1)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(2)]
    watch = threading.Thread(target=reader)
    watch.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    watch.join()
    assert not failed and not torn
    assert page.read_text() in expected
    assert litter(tmp_path) == []


def test_temporary_names_are_unique_and_recognisable(tmp_path):
    target = tmp_path / "index.html"
    a, b = Replacement(target), Replacement(target)
    assert a.tmp != b.tmp and a.tmp.parent == b.tmp.parent == tmp_path
    for r in (a, b):
        assert r.tmp.name.startswith(f".index.html.{os.getpid()}-")
        assert r.tmp.name.endswith(".tmp.html")
        r.abort()
    assert litter(tmp_path) == []


# Litter


def _age(p: Path, seconds: float) -> Path:
    t = time.time() - seconds
    os.utime(p, (t, t))
    return p


def test_a_writer_removes_the_stale_temporaries_of_its_own_target(tmp_path):
    dead = dead_pid()
    names = {
        "stale": (f".index.html.{dead}-abcd1234.tmp.html", 120),
        "fresh": (f".index.html.{dead}-fresh123.tmp.html", 0),  # its writer may be dying
        "alive": (f".index.html.{os.getpid()}-mine1234.tmp.html", 120),
        "abandoned": (f".index.html.{os.getpid()}-old12345.tmp.html", 2 * 86400),
        "other target": (f".other.html.{dead}-abcd1234.tmp.html", 120),
        "lookalike": (f".index.html.{dead}-abcd1234.tmp.html.keep", 120),
    }
    paths = {}
    for k, (name, age) in names.items():
        paths[k] = tmp_path / name
        paths[k].touch()
        _age(paths[k], age)
    write_page(tmp_path / "index.html", "t", "b")
    gone = {k for k, p in paths.items() if not p.exists()}
    assert gone == {"stale", "abandoned"}
    assert (tmp_path / "index.html").read_text().startswith("<!doctype html>")


def test_litter_of_a_killed_writer_is_cleaned_by_the_next_run(tmp_path):
    target = tmp_path / "a.json"
    code = (
        "import os, sys; from batter.base.atomic import replacing\n"
        f"with replacing({str(target)!r}) as tmp:\n"
        "    tmp.write_text('half')\n"
        "    os._exit(9)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], timeout=60)
    assert r.returncode == 9
    (left,) = litter(tmp_path)
    assert clean_litter(target) == []  # too fresh to be sure its writer is gone
    _age(left, 120)
    write_json(target, [2])
    assert litter(tmp_path) == [] and json.loads(target.read_text()) == [2]


# Write errors


def test_enospc_in_a_write_is_one_line_and_the_old_file_stays(tmp_path):
    p = tmp_path / "a.json"
    p.write_text("[1]\n")
    with pytest.raises(BatterError) as e, replacing(p) as tmp:
        tmp.write_text("[2, ")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert str(e.value) == f"cannot write {p}: No space left on device"
    assert p.read_text() == "[1]\n" and litter(tmp_path) == []


@pytest.mark.parametrize("call", ["fsync", "replace", "chmod"])
def test_a_failing_commit_is_one_line_and_the_old_file_stays(tmp_path, monkeypatch, call):
    p = tmp_path / "t.csv"
    write_trace(p, rows=1)
    old = p.read_text()

    def fail(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(atomic.os, call, fail)
    with pytest.raises(BatterError, match=r"^cannot write .*t\.csv: Read-only file system$"):
        write_trace(p, rows=5)
    monkeypatch.undo()
    assert p.read_text() == old and litter(tmp_path) == []


def test_a_full_device_is_one_line():
    with pytest.raises(BatterError, match=r"^cannot write /dev/full: No space left on device$"):
        write_text("/dev/full", "x" * 100_000)
    with pytest.raises(BatterError, match="/dev/full: No space left on device"):
        write_trace(Path("/dev/full"), rows=2000)


def test_a_stroke_table_with_nan_is_refused_before_anything_is_written(tmp_path):
    import dataclasses

    p = tmp_path / "a.json"
    save(flat(0.0), p)
    before = p.read_text()
    with pytest.raises(BatterError, match="success_rate"):
        save(dataclasses.replace(flat(0.0), success_rate=float("nan")), p)
    bad_provenance = dataclasses.replace(flat(0.0), provenance={"x": float("inf")})
    with pytest.raises(BatterError, match="cannot write stroke table"):
        save(bad_provenance, p)
    assert p.read_text() == before and litter(tmp_path) == []
    with pytest.raises(BatterError, match="Out of range float"):
        write_json(tmp_path / "b.json", {"x": float("nan")})
    assert not (tmp_path / "b.json").exists()


def test_unmeasured_crossings_are_null_on_disk_and_nan_in_memory(tmp_path):
    import dataclasses
    import math

    from batter.strokes.table import Crossing

    t = flat(0.0)
    unreached = Crossing(3.25, math.nan, math.nan, math.nan, math.nan, 0.0)
    t = dataclasses.replace(t, crossings=(*t.crossings[:3], unreached), contact_time=math.nan)
    save(t, tmp_path / "a.json")
    d = json.loads((tmp_path / "a.json").read_text())
    assert d["crossings"][3]["t"] is None and d["contact_time"] is None
    back = load(tmp_path / "a.json")
    assert math.isnan(back.crossings[3].y) and math.isnan(back.contact_time)
    assert back.crossings[:3] == t.crossings[:3]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: d / "sub", "is a directory"),
        (lambda d: d / "file" / "x.json", "Not a directory"),
    ],
)
def test_a_path_that_cannot_be_a_file_is_one_line(tmp_path, make, message):
    (tmp_path / "sub").mkdir()
    (tmp_path / "file").write_text("")
    with pytest.raises(BatterError, match=message) as e:
        write_json(make(tmp_path), [1])
    assert "\n" not in str(e.value) and ".tmp" not in str(e.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_an_unwritable_directory_is_one_line(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        with pytest.raises(BatterError, match="Permission denied"):
            write_json(d / "a.json", [1])
        with pytest.raises(BatterError, match="not writable"):
            check_output(d / "a.json", "--x")
    finally:
        d.chmod(0o755)


# Checks before work


@pytest.mark.parametrize(
    "path, kwargs, message",
    [
        ("file/under.csv", {}, "file is a file, not a directory"),
        ("file/deeper/under.csv", {}, "file is a file, not a directory"),
        ("missing/t.csv", {}, "does not exist"),
        ("dir", {}, "it is a directory"),
        ("file", {"directory": True}, "exists and is not a directory"),
        ("file/report", {"directory": True}, "file is a file, not a directory"),
        ("/proc/x", {"directory": True}, "cannot create files in /proc"),
        ("/proc/x.csv", {}, "cannot create files in /proc"),
        ("v.avi", {"formats": atomic.VIDEO_WRITERS}, "must end in .gif or .mp4"),
    ],
)
def test_check_output_refuses(tmp_path, path, kwargs, message):
    (tmp_path / "file").write_text("")
    (tmp_path / "dir").mkdir()
    p = Path(path) if path.startswith("/") else tmp_path / path
    with pytest.raises(BatterError, match=message) as e:
        check_output(p, "--out", **kwargs)
    assert str(e.value).startswith(f"cannot write --out {p}: ")
    assert litter(tmp_path) == []


def test_check_output_accepts(tmp_path):
    (tmp_path / "dir").mkdir()
    check_output(tmp_path / "new.csv", "--trace")
    check_output(tmp_path / "dir", "--report", directory=True)
    check_output(tmp_path / "a" / "b", "--report", directory=True)
    check_output(Path("/dev/null"), "--trace")
    check_output(tmp_path / "v.gif", "--video", formats=atomic.VIDEO_WRITERS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir"]


def test_an_mp4_needs_ffmpeg(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(BatterError, match="needs ffmpeg"):
        check_output(tmp_path / "v.mp4", "--video", formats=atomic.VIDEO_WRITERS)
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    check_output(tmp_path / "v.mp4", "--video", formats=atomic.VIDEO_WRITERS)


def test_a_read_only_file_system_is_refused(tmp_path, monkeypatch):
    real = os.statvfs

    class ReadOnly:
        def __init__(self, st):
            self.f_flag = st.f_flag | os.ST_RDONLY

    monkeypatch.setattr(atomic.os, "statvfs", lambda p: ReadOnly(real(p)))
    with pytest.raises(BatterError, match="read-only file system"):
        check_output(tmp_path / "t.csv", "--trace")


def test_an_output_is_never_an_input_nor_inside_one(tmp_path):
    d = tmp_path / "strokes"
    d.mkdir()
    (d / "a.json").write_text("{}")
    (tmp_path / "t.csv").write_text("x")
    refused = [
        (tmp_path / "t.csv", {"trace": tmp_path / "t.csv"}, "it is the trace input"),
        (d, {"--strokes": d}, "it is the --strokes input"),
        (d / "a.json", {"--strokes": d}, "inside the --strokes folder"),
        (d / "new" / "r", {"--strokes": d}, "inside the --strokes folder"),
        (tmp_path, {"trace": tmp_path / "t.csv"}, "it holds the trace input"),
        (tmp_path / "link", {"--strokes": d}, "it is the --strokes input"),  # a link to it
    ]
    (tmp_path / "link").symlink_to(d)
    for out, inputs, why in refused:
        with pytest.raises(BatterError, match=why):
            atomic.check_apart(out, "--out", inputs)
    # Beside an input, above a folder input, or with no input given: fine.
    atomic.check_apart(tmp_path / "o.csv", "--out", {"trace": tmp_path / "t.csv", "x": None})
    atomic.check_apart(tmp_path, "--out", {"--strokes": d})


def test_a_folder_written_in_part_is_checked_by_what_it_writes(tmp_path):
    """A run folder holds the search's own files beside anything else: only what it writes
    there may not be an input, hold one, or lie in one."""
    out = tmp_path / "run"
    (out / "strokes").mkdir(parents=True)
    (out / "mine.db").write_text("x")
    (out / "summary.json").write_text("x")
    writes = ("strokes", "summary.json", "report")
    refused = [
        ({"--storage": out / "summary.json"}, "its summary.json would overwrite the --storage"),
        ({"--warm-start": out / "strokes"}, "its strokes would overwrite the --warm-start"),
        ({"obs": out / "report" / "index.html"}, "its report would overwrite the obs input"),
        ({"--strokes": out}, "it is the --strokes input"),
    ]
    for inputs, why in refused:
        with pytest.raises(BatterError, match=why):
            atomic.check_apart(out, "--out", inputs, writes=writes)
    # What it does not write is its own business: a database beside the run's files.
    atomic.check_apart(out, "--out", {"--storage": out / "mine.db"}, writes=writes)
    # Another output of the same command counts as one, and says so.
    with pytest.raises(BatterError, match="it is the --trace output"):
        atomic.check_apart(
            tmp_path / "v.gif", "--video", {}, outputs=[("--trace", tmp_path / "v.gif")]
        )


def test_a_loop_of_links_as_an_output_or_an_input_is_one_line(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(BatterError, match=r"cannot use --out .*a loop of symbolic links"):
        atomic.check_apart(tmp_path / "a", "--out", {"--strokes": tmp_path / "s"})
    with pytest.raises(BatterError, match=r"cannot use --warm-start .*a loop of symbolic links"):
        atomic.check_apart(tmp_path / "o", "--out", {"--warm-start": tmp_path / "b"})


def test_a_staged_folder_is_all_or_none(tmp_path):
    out = tmp_path / "report"
    out.mkdir()
    (out / "old.png").write_text("old")
    (out / "index.html").write_text("old page")
    os.chmod(out / "index.html", 0o640)
    with atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "index.html", "new page")
        atomic.write_text(stage / "sub" / "a.json", "{}")
        assert not (out / "sub").exists()  # nothing in place before the block ends
    assert (out / "index.html").read_text() == "new page"
    assert stat.S_IMODE((out / "index.html").stat().st_mode) == 0o640  # a replaced file's mode
    assert (out / "sub" / "a.json").read_text() == "{}"
    assert (out / "old.png").read_text() == "old"  # what it does not write stays
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "old.png", "sub"]
    with pytest.raises(RuntimeError), atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "index.html", "half")
        atomic.write_text(stage / "sub" / "b.json", "{}")
        raise RuntimeError("disk full")
    assert (out / "index.html").read_text() == "new page"
    assert sorted(p.name for p in (out / "sub").iterdir()) == ["a.json"]
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "old.png", "sub"]


def test_a_staged_folder_writes_into_folders_and_through_links(tmp_path):
    """A folder in place, or a link to one, is written into, never replaced: a link to
    someone's folder must not cost them its other files."""
    out = tmp_path / "cal"
    (out / "report").mkdir(parents=True)
    (out / "report" / "theirs.png").write_text("x")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    (out / "linked").symlink_to(elsewhere)
    target = tmp_path / "elsewhere.json"
    (out / "physics.json").symlink_to(target)
    with atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "physics.json", "{}")
        atomic.write_text(stage / "report" / "index.html", "page")
        atomic.write_text(stage / "linked" / "index.html", "page")
    assert sorted(p.name for p in (out / "report").iterdir()) == ["index.html", "theirs.png"]
    assert sorted(p.name for p in elsewhere.iterdir()) == ["index.html", "keep.txt"]
    assert (out / "linked").is_symlink() and (out / "physics.json").is_symlink()
    assert target.read_text() == "{}"
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_a_staged_folder_onto_another_file_system_is_copied_beside_each_place(
    tmp_path, monkeypatch
):
    """A report/ linked to another disk cannot take a rename from the staging folder: each file
    is copied beside its place first, then renamed (as if every folder were on another disk)."""
    out = tmp_path / "cal"
    (out / "report").mkdir(parents=True)
    (out / "report" / "fig.png").write_text("old")
    os.chmod(out / "report" / "fig.png", 0o600)
    monkeypatch.setattr(atomic, "_same_device", lambda src, folder: False)
    with atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "physics.json", "{}")
        atomic.write_text(stage / "report" / "fig.png", "new")
        atomic.write_text(stage / "report" / "deep" / "index.html", "page")
    assert (out / "physics.json").read_text() == "{}"
    assert (out / "report" / "fig.png").read_text() == "new"
    assert stat.S_IMODE((out / "report" / "fig.png").stat().st_mode) == 0o600
    assert (out / "report" / "deep" / "index.html").read_text() == "page"
    assert [p.name for p in out.rglob(".*")] == []  # no copies or staging left


def test_a_staged_folder_that_cannot_be_put_in_place_changes_nothing(tmp_path, monkeypatch):
    """The disk behind a linked report/ fills up while the files are copied beside their
    places: none is renamed, the copies made are removed, and a folder made for them too."""
    out = tmp_path / "rep"
    out.mkdir()
    for name in ("a.png", "index.html"):
        (out / name).write_text("old")
    monkeypatch.setattr(atomic, "_same_device", lambda src, folder: False)
    real = tempfile.mkstemp
    calls = []

    def full(*args, **kwargs):  # the second copy finds the disk full
        calls.append(1)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    with pytest.raises(BatterError, match="No space left"), atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "a.png", "new")
        atomic.write_text(stage / "new" / "b.png", "new")
        atomic.write_text(stage / "index.html", "new")
        monkeypatch.setattr(atomic.tempfile, "mkstemp", full)  # from the moves on
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "index.html"]
    assert [p.read_text() for p in sorted(out.iterdir())] == ["old", "old"]


def test_a_staging_folder_a_killed_writer_left_is_removed(tmp_path):
    p = subprocess.Popen(["true"])  # its pid is gone once it has been waited for
    p.wait()
    litter = tmp_path / f"{atomic.STAGE_PREFIX}{p.pid}-abcdefgh"
    litter.mkdir()
    (litter / "index.html").write_text("half")
    old = time.time() - 2 * atomic.STALE_AFTER
    os.utime(litter, (old, old))
    with atomic.staged_folder(tmp_path):
        pass
    assert not litter.exists()


def test_a_staged_folder_it_made_is_gone_when_its_work_fails(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(RuntimeError), atomic.staged_folder(out) as stage:
        atomic.write_text(stage / "index.html", "half")
        raise RuntimeError("disk full")
    assert not out.exists()


def test_a_linked_output_inside_a_folder_is_checked_where_it_points(tmp_path):
    """A report's index.html linked into a folder that cannot take it was found only after
    the game, with the report's other files already replaced."""
    out = tmp_path / "rep"
    out.mkdir()
    (out / "index.html").symlink_to(tmp_path / "missing" / "index.html")
    with pytest.raises(BatterError, match=r"index\.html"):
        check_output(out, "--report", directory=True, inside={"index.html": False})
    (tmp_path / "r2").mkdir()
    (tmp_path / "r2" / "report").write_text("a file where the report's folder goes")
    with pytest.raises(BatterError, match="is not a directory"):
        check_output(tmp_path / "r2", "--out", directory=True, inside={"report": True})
