"""Reports as built by the commands: their PNGs, their pages in a real headless browser, and
full-page screenshots of them (under the test's tmp folder; also copied to $BATTER_SHOTS when
that is set, for a person to look at)."""

import contextlib
import csv
import io
import json
import os
import re
import shutil
import struct
import subprocess

import numpy as np
import optuna
import pytest
from helpers import result

from batter.play.cli import main as play_main
from stroke_search.commands.report import main as report_main
from stroke_search.commands.search import main as search_main
from stroke_search.engine.outcomes import SCORED, WIDE
from stroke_search.loop.run_folder import RunFolder
from stroke_search.reports.search_report import outcome_counts, table_rows

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (CI installs it)"
)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--virtual-time-budget=10000",
]


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def chromium(page, *args):
    return subprocess.run(
        [
            CHROMIUM,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={page.parent / '.chromium'}",
            *args,
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )


def browser_image_sizes(page):
    """Open the page in headless Chromium; return each image's natural size, as loaded."""
    r = chromium(page, "--dump-dom")
    m = re.search(r'data-images="([^"]*)"', r.stdout)
    assert m, f"the page's load handler did not run: {r.stderr[-500:]}"
    return [tuple(int(v) for v in s.split("x")) for s in m.group(1).split(",") if s]


def screenshot(page, out, width=1300, height=12000):
    """A full-page screenshot: the page in a window taller than it, cut below its last pixel."""
    from PIL import Image, ImageChops

    r = chromium(page, f"--screenshot={out}", f"--window-size={width},{height}")
    assert out.is_file(), r.stderr[-500:]
    im = Image.open(out).convert("RGB")
    box = ImageChops.difference(im, Image.new("RGB", im.size, "white")).getbbox()
    assert box is not None, f"{page} rendered blank"
    assert box[3] < height - 10, f"{page} is taller than {height} px"
    im.crop((0, 0, width, box[3] + 30)).save(out)
    shots = os.environ.get("BATTER_SHOTS")
    if shots:
        os.makedirs(shots, exist_ok=True)
        shutil.copy(out, os.path.join(shots, out.name))
    return im.crop((0, 0, width, box[3] + 30))


# --- data functions ----------------------------------------------------------------------------


def test_table_rows_and_outcomes():
    rows = table_rows(
        [("a", result([0.6] * 4)), ("b", result([0.0, 1.2], outcomes=[SCORED, WIDE]))], 0.6
    )
    assert rows[0].terms["total"] == pytest.approx(0) and rows[0].success_rate == 1
    assert rows[1].success_rate == 0.5 and rows[1].terms["miss"] > 0
    counts = outcome_counts([("b", result([0.0, 1.2], outcomes=[SCORED, WIDE]))])
    assert counts.counts[0]["scored"] == 1 and counts.counts[0]["wide"] == 1


# --- built reports -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def search_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("search")
    said = io.StringIO()
    with contextlib.redirect_stdout(said):
        code = search_main(
            [
                "--target",
                "right",
                "--trials",
                "12",
                "--rollouts",
                "4",
                "--batch",
                "4",
                "--out",
                str(out),
                "--quiet",
            ]
        )
    assert code == 0
    (out / "said.txt").write_text(said.getvalue())
    return out


@pytest.fixture(scope="module")
def play_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("play")
    video = out / "game.gif"
    assert (
        play_main(
            [
                "--level",
                "hard",
                "--seed",
                "1",
                "--report",
                str(out / "report"),
                "--video",
                str(video),
                "--trace",
                str(out / "trace.csv"),
                "--quiet",
            ]
        )
        == 0
    )
    return out


@pytest.fixture(scope="module")
def shipped_report(tmp_path_factory):
    from stroke_search.reports.set_report import build_shipped_report

    return build_shipped_report(tmp_path_factory.mktemp("shipped"))


@pytest.mark.slow
def test_search_report_pngs(search_run):
    rep = search_run / "report"
    widths = {
        "fan.png": 1000,
        "baseline.png": 1000,
        "crossings.png": 1100,
        "history.png": 1000,
        "importances.png": 600,
        "parallel.png": 1000,
        "remeasure.png": 1000,
    }
    for name, width in widths.items():
        w, h = png_size(rep / name)
        assert w == width and 100 < h < 1500, (name, h)
        assert os.path.getsize(rep / name) > 3000, name
    assert png_size(rep / "filmstrip.png") == (360 * 3, 270 * 2)
    page = (rep / "index.html").read_text()
    assert page.index("Verdict:") < page.index("Ball paths")  # the verdict first
    assert "../winner_paths.png" in page and (search_run / "winner_paths.png").is_file()
    # A new study starts from the shipped stroke for its target (batter-search's default).
    for said in ("started its strokes from", "READY", "warm-started</b>: 1", "optuna-dashboard"):
        assert said.lower() in page.lower(), said


@pytest.mark.slow
def test_a_quiet_search_prints_only_its_verdict(search_run):
    lines = (search_run / "said.txt").read_text().splitlines()
    assert lines and lines[0].startswith("verdict for search_right")
    assert not any(line.startswith(("wrote", "12 trials")) for line in lines)


@pytest.mark.slow
def test_the_study_opens_through_optunas_own_api(search_run):
    """What optuna-dashboard does with ``<out>/study.journal``."""
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    summary = RunFolder(search_run).read_summary()
    storage = JournalStorage(JournalFileBackend(str(RunFolder(search_run).journal)))
    assert [s.study_name for s in optuna.get_all_study_summaries(storage)] == [summary.study]
    study = optuna.load_study(study_name=summary.study, storage=storage)
    assert len(study.trials) == summary.trials == 12
    assert study.best_value == pytest.approx(summary.best_trial_cost)


@pytest.mark.slow
def test_play_report_and_video(play_run):
    from PIL import Image

    rep = play_run / "report"
    assert png_size(rep / "timeline.png") == (1000, 260)
    assert png_size(rep / "prediction.png") == (1000, 760)
    assert png_size(rep / "paths.png")[0] == 1100
    play = json.loads((rep / "play.json").read_text())
    assert play["level"] == "hard" and len(play["balls"]) >= 1
    gif = Image.open(play_run / "game.gif")
    assert gif.size == (320, 240) and gif.n_frames == 1000  # 40 s at 25 fps
    frame = np.asarray(gif.convert("RGB"))
    assert frame[:30].mean() < frame[60:].mean()  # the caption's dark band across the top
    page = (rep / "index.html").read_text()
    assert "score 100.00" not in page and "−0.0" not in page and "-0.0 " not in page
    # The page names the folder it was moved into, not the one it was staged in.
    assert f"Rebuild this page with <code>batter-report {rep}</code>" in page
    assert ".staging" not in page


@pytest.mark.slow
def test_the_trace_marks_each_balls_end(play_run):
    rows = list(csv.DictReader(io.StringIO((play_run / "trace.csv").read_text())))
    play = json.loads((play_run / "report" / "play.json").read_text())
    ended = [(r["t"], r["event"]) for r in rows if r["event"] not in ("", "spawn")]
    decided = [b for b in play["balls"] if b["t_end"] < play["sim_time"] - 1e-9]
    assert [e for _, e in ended] == [b["outcome"] for b in decided]
    assert rows[0]["event"] == "spawn" and rows[0]["ball"] == "1"
    for t, _ in ended:  # the row of a ball's end already shows the next ball, or the parked one
        r = next(r for r in rows if r["t"] == t)
        assert (float(r["ball_x"]), float(r["ball_y"])) in ((-1.0, -0.5), (0.0, -10.0))


@pytest.mark.slow
def test_batter_report_rebuilds_both(search_run, play_run, capsys):
    for d, page in (
        (search_run, search_run / "report" / "index.html"),
        (play_run / "report", play_run / "report" / "index.html"),
    ):
        page.unlink()
        assert report_main([str(d)]) == 0
        assert page.is_file()
    assert report_main([str(play_run / "nothing")]) == 2


def _disk_full(*args, **kwargs):
    raise OSError(28, "No space left on device", "figure.png")


def test_a_search_that_fails_writing_its_outputs_leaves_none_of_them(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    argv = ["--target", "left", "--trials", "3", "--rollouts", "2", "--batch", "3"]
    argv += ["--out", str(out), "--quiet"]
    # The report is the last output written: the tables, summary and artifacts before it
    # are already staged when the disk fills up.
    monkeypatch.setattr("stroke_search.commands.search.build_search_report", _disk_full)
    assert search_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0]
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "study.journal"]
    monkeypatch.undo()
    # The study kept its trials; resumed, the run writes every output.
    assert search_main([*argv[:-3], "--out", str(out), "--resume", "--quiet"]) == 0
    run = RunFolder(out)
    for p in (run.summary, run.strokes / "search_left.json", run.report / "index.html"):
        assert p.is_file(), p
    assert not [p for p in out.rglob(".staging.*")]


def test_a_report_rebuild_that_fails_leaves_the_old_report(search_run, tmp_path, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(search_run, run)
    # An old report that the rebuild's figures would replace (history.png is drawn before the
    # parameters' figure fails).
    for p in (run / "report").iterdir():
        p.write_bytes(b"the report before")
    before = {p.name: p.read_bytes() for p in (run / "report").iterdir()}
    monkeypatch.setattr("stroke_search.reports.search_report.draw_parallel", _disk_full)
    assert report_main([str(run)]) == 2
    assert {p.name: p.read_bytes() for p in (run / "report").iterdir()} == before


@pytest.mark.slow
@needs_chromium
def test_reports_in_a_real_browser(search_run, play_run, shipped_report):
    for page, n in (
        (search_run / "report" / "index.html", 8),
        (play_run / "report" / "index.html", 3),
        (shipped_report, 3),
    ):
        sizes = browser_image_sizes(page)
        assert len(sizes) == n, page
        assert all(w > 0 and h > 0 for w, h in sizes)


@pytest.mark.slow
@needs_chromium
def test_full_page_screenshots(search_run, play_run, shipped_report, tmp_path):
    for page, name, least in (
        (search_run / "report" / "index.html", "search_report.png", 4000),
        (play_run / "report" / "index.html", "play_report.png", 2500),
        (shipped_report, "shipped_report.png", 1800),
    ):
        im = screenshot(page, tmp_path / name)
        assert im.height > least, (name, im.height)
