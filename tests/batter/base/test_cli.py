"""The commands' ends: Ctrl-C, SIGTERM, a closed pipe, and outputs refused before the game."""

import os
import shutil
import signal
import stat
import subprocess
import sys
import time

import pytest
from helpers import ROOT

from batter.base.cli import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, run
from batter.base.errors import BatterError
from batter.strokes.table import DEFAULT_DIR

# What the installed batter-play runs (pyproject's [project.scripts]), without depending on the
# scripts having been regenerated.
PLAY = [sys.executable, "-c", "import sys; from batter.play.entry import main; sys.exit(main())"]


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr and "Exception" not in stderr, stderr
    return lines[0]


def test_run_turns_each_ending_into_one_line_and_a_code(capsys):
    def raising(e: BaseException):
        def body() -> int:
            raise e

        return body

    assert run("p", raising(BatterError("bad"))) == 2
    assert run("p", raising(KeyboardInterrupt())) == EXIT_INTERRUPTED
    assert run("p", raising(BrokenPipeError())) == EXIT_BROKEN_PIPE
    assert run("p", lambda: 0) == 0
    assert capsys.readouterr().err.splitlines() == ["p: error: bad", "p: interrupted"]


def test_an_error_line_cuts_a_number_too_long_to_read(capsys):
    def body() -> int:
        raise BatterError(f"servo_gain {'7' * 200} is outside 0.01..100\nsecond")

    assert run("p", body) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == f"p: error: servo_gain {'7' * 20}...(200 digits) is outside 0.01..100\\nsecond"


def test_run_treats_sigterm_as_ctrl_c_and_then_restores_it(capsys):
    def body() -> int:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises before this ends
        return 0

    before = signal.getsignal(signal.SIGTERM)
    assert run("p", body) == EXIT_INTERRUPTED
    assert signal.getsignal(signal.SIGTERM) is before
    assert capsys.readouterr().err == "p: interrupted\n"


def test_sigterm_inside_a_gentle_stop_is_gentle(capsys):
    from stroke_search.loop.interrupt import GentleStop

    def body() -> int:
        with GentleStop() as stop:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
            return 0 if stop.requested else 1

    assert run("p", body) == 0


def test_ctrl_c_while_the_program_is_imported_is_one_line(tmp_path, monkeypatch, capsys):
    from batter.base.cli import launch

    (tmp_path / "slow_to_import.py").write_text("raise KeyboardInterrupt\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert launch("batter-x", "slow_to_import") == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "batter-x: interrupted\n"


def test_the_commands_are_the_thin_entry_points():
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    entry = {
        "batter-play": "batter.play.entry",
        "batter-search": "stroke_search.entry",
        "batter-report": "stroke_search.entry",
        "batter-remeasure": "stroke_search.entry",
    }
    for name, module in entry.items():
        assert scripts[name].partition(":")[0] == module, name
    code = (
        "import sys, batter.play.entry, stroke_search.entry; print(' '.join(sorted(sys.modules)))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert not {"numpy", "mujoco", "optuna"} & set(loaded)


def test_sigint_during_start_up_is_one_line():
    code = (
        "import sys; from batter.play.entry import main; "
        "print('ready', file=sys.stderr, flush=True); sys.exit(main())"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code, "--level", "hard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        # A shell's background job ignores SIGINT, and Python then keeps ignoring it: restore
        # the default, so the child meets Ctrl-C as a user's terminal delivers it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert p.stderr is not None
    assert p.stderr.readline() == "ready\n"
    # Past the microseconds from that line into run(), even on a loaded machine (the tests run
    # one per core); numpy and MuJoCo take most of a second.
    time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED
    assert one_line(err) == "batter-play: interrupted"


def test_ctrl_c_and_sigterm_both_during_an_import_end_once(tmp_path):
    """Both signals held while a module loads: one interruption, one line, exit 130."""
    (tmp_path / "slowstart.py").write_text(
        "import sys, time\nprint('importing', file=sys.stderr, flush=True)\ntime.sleep(3)\n"
        "def main():\n    return 0\n"
    )
    code = "import sys; from batter.base.cli import launch; sys.exit(launch('prog', 'slowstart'))"
    p = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(tmp_path)},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert p.stderr is not None
    assert p.stderr.readline() == "importing\n"
    p.send_signal(signal.SIGINT)
    p.send_signal(signal.SIGTERM)
    t0 = time.time()
    _, err = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED
    assert one_line(err) == "prog: interrupted"
    assert time.time() - t0 > 1.0  # held until the import was done, not cut into it


def _wait_for(cond, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return
        time.sleep(0.05)
    raise AssertionError("timed out")


def test_sigterm_mid_game_is_exit_130_one_line_and_no_trace(tmp_path):
    trace = tmp_path / "t.csv"
    p = subprocess.Popen(
        [*PLAY, "--level", "easy", "--trace", str(trace)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(lambda: any(tmp_path.glob(".t.csv.*")))  # the game has started
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED
    assert one_line(err) == "batter-play: interrupted"
    assert list(tmp_path.iterdir()) == []  # no trace and no temporary


@pytest.mark.parametrize("quiet", [False, True])
def test_a_closed_pipe_ends_quietly(quiet):
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first line
    p = subprocess.Popen(
        [*PLAY, "--level", "easy", *(["--quiet"] if quiet else [])],
        stdout=w,
        stderr=subprocess.PIPE,
        text=True,
    )
    os.close(w)
    _, err = p.communicate(timeout=300)
    assert p.returncode == EXIT_BROKEN_PIPE and err == "", err


@pytest.mark.parametrize("args", [["--level", "easy", "--quiet"], ["--level", "nope"]])
def test_a_full_or_closed_stdout_is_one_line(args):
    """stdout on a full disk (/dev/full) and stdout closed at the start: one line on stderr,
    exit 2 (an unknown level gives its own line, exit 2, with stdout closed too)."""
    with open("/dev/full", "w") as full:
        r = subprocess.run([*PLAY, *args], stdout=full, stderr=subprocess.PIPE, text=True)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert ("No space left" in line) if args[1] == "easy" else ("unknown level" in line)
    r = subprocess.run(
        [*PLAY, *args],
        stdout=None,
        stderr=subprocess.PIPE,
        text=True,
        pass_fds=(),
        close_fds=True,
        preexec_fn=lambda: os.close(1),
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.splitlines()) == 1
    assert ("stdout is closed" if args[1] == "easy" else "unknown level") in r.stderr


def test_the_entry_modules_hold_the_stops_from_their_first_line():
    """An installed command's entry module holds Ctrl-C and SIGTERM before anything else of
    ours loads, and launch lets them through again once the program is in."""
    code = (
        "import signal, sys; from batter.play import entry; from batter.base import early; "
        "held = signal.pthread_sigmask(signal.SIG_BLOCK, []); "
        "print(int(signal.SIGINT in held and signal.SIGTERM in held), early.before is not None)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.split() == ["1", "True"]
    code = (
        "import signal, sys; from stroke_search import entry; from batter.base import cli; "
        "mask = lambda: signal.pthread_sigmask(signal.SIG_BLOCK, []); "
        "main = lambda: print(int(signal.SIGINT in mask() or signal.SIGTERM in mask())) or 0; "
        "cli._import = lambda m: type('P', (), {'main': staticmethod(main)}); "
        "cli.launch('x', 'y'); print(int(signal.SIGINT in mask() or signal.SIGTERM in mask())); "
        "entry.early.hold_to_the_end(0); print(int(signal.SIGINT in mask() and signal.SIGTERM in mask()))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # Let through while the program runs, and after launch (a caller in the same process);
    # held again by the entry function once the command has ended and said so.
    assert r.stdout.split() == ["0", "0", "1"]


def test_head_reads_one_line_and_the_game_stops_without_a_traceback():
    cmd = " ".join(PLAY[:2]) + f' "{PLAY[2]}" --level easy | head -1; echo "${{PIPESTATUS[0]}}"'
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)
    first, status = r.stdout.splitlines()
    assert first.startswith("level easy") and status == str(EXIT_BROKEN_PIPE)
    assert r.stderr == ""


@pytest.mark.parametrize(
    "args, message",
    [
        (["--report", "/proc/x"], "cannot create files in /proc"),
        (["--trace", "{file}/under_a_file.csv"], "is a file, not a directory"),
        (["--trace", "{dir}"], "it is a directory"),
        (["--report", "{file}"], "exists and is not a directory"),
        (["--video", "{dir}/v.avi"], "must end in .gif or .mp4"),
        (["--strokes", "{strokes}", "--report", "{strokes}/r"], "inside the --strokes folder"),
        (
            ["--strokes", "{strokes}/search_left.json", "--trace", "{strokes}/search_left.json"],
            "it is the --strokes input",
        ),
    ],
)
def test_outputs_are_refused_before_the_game(tmp_path, args, message):
    f = tmp_path / "file"
    f.write_text("")
    shutil.copytree(DEFAULT_DIR, tmp_path / "strokes", ignore=shutil.ignore_patterns("[!s]*"))
    args = [a.format(file=f, dir=tmp_path, strokes=tmp_path / "strokes") for a in args]
    start = time.time()
    r = subprocess.run(
        [*PLAY, "--level", "hard", *args], capture_output=True, text=True, timeout=60
    )
    took = time.time() - start
    assert r.returncode == 2 and message in one_line(r.stderr), r.stderr
    assert took < 10  # the start-up takes about a second, more on a loaded machine
    assert r.stdout == ""  # not even the game's first line


def test_a_trace_to_dev_null_plays_and_leaves_the_device():
    r = subprocess.run(
        [*PLAY, "--level", "hard", "--quiet", "--trace", "/dev/null"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0 and r.stdout.startswith("score: "), r.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_stop_that_python_could_not_raise_still_ends_the_command(capsys):
    """A Ctrl-C that lands in a weakref callback is only 'ignored' by Python, and the command
    would go on to exit 0; it ends as an interrupted one, in one line."""
    import weakref

    class Thing:
        pass

    def body() -> int:
        def stop(_ref: object) -> None:
            raise KeyboardInterrupt

        thing = Thing()
        ref = weakref.ref(thing, stop)
        del thing
        assert ref() is None
        return 0

    assert run("p", body) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "p: interrupted\n"
    assert run("p", lambda: 0) == 0  # the next command starts afresh


def test_a_command_stopped_gently_says_so_once(capsys):
    assert run("p", lambda: EXIT_INTERRUPTED) == EXIT_INTERRUPTED
    assert run("q", lambda: run("q", lambda: EXIT_INTERRUPTED)) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "p: interrupted\nq: interrupted\n"


def test_an_error_line_is_cut_to_what_can_be_read(capsys):
    from batter.base.cli import LINE_CHARS

    def body() -> int:
        raise BatterError(f"direction {'x' * 500_000!r} is not a number; " + "word " * 2000)

    assert run("p", body) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < LINE_CHARS + 100
    assert "xxxxxxxxxx...(500002 characters)" in err


def test_an_unforeseen_file_error_names_its_path(tmp_path, capsys):
    long = tmp_path / ("a" * 300)

    def body() -> int:
        long.read_text()
        return 0

    assert run("p", body) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "File name too long" in err and "cannot write" not in err


def test_an_argument_error_is_one_line_too(capsys):
    from batter.play.cli import main

    with pytest.raises(SystemExit, match="2"):
        main(["--bogus\nx"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--bogus\\nx" in err
    with pytest.raises(SystemExit, match="2"):
        main(["--" + "x" * 5000])
    assert len(capsys.readouterr().err) < 300


@pytest.mark.parametrize("value", ["-1e-300", "-2E+3", "-.5e1", "-inf", "-Infinity", "-nan", "-7"])
def test_a_negative_number_in_any_spelling_is_a_value_not_an_option(value):
    from batter.base.cli import ArgumentParser

    ap = ArgumentParser(prog="p")
    ap.add_argument("--target")
    ap.add_argument("--seeds")
    assert ap.parse_args(["--target", value, "--seeds", "1"]).target == value


def test_a_word_after_a_dash_is_still_an_option(capsys):
    from batter.base.cli import ArgumentParser

    ap = ArgumentParser(prog="p")
    ap.add_argument("--target")
    for bad in (["--target", "-x"], ["--target", "-e5"], ["--target", "-1e"]):
        with pytest.raises(SystemExit, match="2"):
            ap.parse_args(bad)
        assert "expected one argument" in capsys.readouterr().err


def test_help_into_a_closed_stdout_is_an_error():
    r = subprocess.run(
        [*PLAY, "--help"],
        stdout=None,
        stderr=subprocess.PIPE,
        text=True,
        close_fds=True,
        preexec_fn=lambda: os.close(1),
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "stdout is closed" in r.stderr


def test_a_stop_the_parent_ignores_stays_ignored_while_the_program_loads():
    """A script's background job ignores Ctrl-C; held from the first line, the ignored signal
    was still taken as a stop once the modules had loaded."""

    def ignore() -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    p = subprocess.Popen(
        [*PLAY, "--level", "easy", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=ignore,
    )
    time.sleep(0.2)  # while the modules load
    p.send_signal(signal.SIGTERM)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0 and "interrupted" not in err, err
    assert "score" in out
