"""Reports: their data functions, their PNGs, and the pages in a real headless browser."""

import json
import os
import re
import shutil
import struct
import subprocess

import numpy as np
import pytest
from test_cost import result

from batter.play.cli import main as play_main
from batter.play.play_report import prediction_data, timeline_data
from stroke_search.commands.report import main as report_main
from stroke_search.commands.search import main as search_main
from stroke_search.engine.outcomes import SCORED, WIDE
from stroke_search.reports.search_report import (
    crossing_data,
    outcome_counts,
    table_rows,
)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def browser_image_sizes(page):
    """Open the page in headless Chromium; return each image's natural size, as loaded."""
    r = subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={page.parent / '.chromium'}",
            "--virtual-time-budget=10000",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    m = re.search(r'data-images="([^"]*)"', r.stdout)
    assert m, f"the page's load handler did not run: {r.stderr[-500:]}"
    return [tuple(int(v) for v in s.split("x")) for s in m.group(1).split(",") if s]


# --- data functions ----------------------------------------------------------------------------


def test_crossing_data_keeps_finite_values():
    d = crossing_data(["a"], [result([0.1, np.nan, 0.3])])
    assert d.lines == (2.0, 2.5, 3.0, 3.25)
    assert [len(v) for v in d.ys[0]] == [2, 2, 2, 2]
    assert np.allclose(d.ys[0][3], [0.1, 0.3])


def test_table_rows_and_outcomes():
    rows = table_rows(
        [("a", result([0.6] * 4)), ("b", result([0.0, 1.2], outcomes=[SCORED, WIDE]))], 0.6
    )
    assert rows[0].terms["total"] == pytest.approx(0) and rows[0].success_rate == 1
    assert rows[1].success_rate == 0.5 and rows[1].terms["miss"] > 0
    counts = outcome_counts([("b", result([0.0, 1.2], outcomes=[SCORED, WIDE]))])
    assert counts.counts[0]["scored"] == 1 and counts.counts[0]["wide"] == 1


def test_timeline_data_spans():
    spans = timeline_data([(0.5, "waiting"), (2.0, "pre_stroke"), (2.4, "stroke")], 3.0)
    assert [(s.state, s.start, s.end) for s in spans] == [
        ("precycle", 0.0, 0.5),
        ("waiting", 0.5, 2.0),
        ("pre_stroke", 2.0, 2.4),
        ("stroke", 2.4, 3.0),
    ]


def test_prediction_data_aligns_horizon():
    t = np.arange(0, 10, 0.02)
    truth = np.column_stack([np.sin(t), np.cos(t), t * 0])
    pred = np.column_stack([np.sin(t + 1.0), np.cos(t + 1.0), t * 0 + 0.1])  # made 1 s ahead
    d = prediction_data(t, truth, pred, 1.0)
    assert np.allclose(d.rms[:2], 0, atol=1e-9) and d.rms[2] == pytest.approx(0.1)


# --- built reports -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def search_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("search")
    assert (
        search_main(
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
        == 0
    )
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
                "--quiet",
            ]
        )
        == 0
    )
    return out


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


@pytest.mark.slow
def test_play_report_and_video(play_run):
    rep = play_run / "report"
    assert png_size(rep / "timeline.png") == (1000, 260)
    assert png_size(rep / "prediction.png") == (1000, 600)
    play = json.loads((rep / "play.json").read_text())
    assert play["level"] == "hard" and len(play["balls"]) >= 1
    gif = (play_run / "game.gif").read_bytes()
    assert gif[:6] in (b"GIF89a", b"GIF87a") and len(gif) > 10000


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


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (CI installs it)")
def test_reports_in_a_real_browser(search_run, play_run):
    for page, n in (
        (search_run / "report" / "index.html", 8),
        (play_run / "report" / "index.html", 2),
    ):
        sizes = browser_image_sizes(page)
        assert len(sizes) == n
        assert all(w > 0 and h > 0 for w, h in sizes)
