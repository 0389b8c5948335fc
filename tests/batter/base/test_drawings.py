"""Figures drawn side by side in forked processes: the same files as drawn one by one, errors
raised as they were, and no fork while another thread runs."""

import os
import threading

import pytest

from batter.base.drawings import Drawings
from batter.base.errors import OutputError


def draw(path, n):
    """A small real figure, and the process that drew it beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from batter.base.atomic import save_figure, write_text

    fig, ax = plt.subplots(figsize=(2, 2), dpi=50)
    ax.plot(range(n), [k * k for k in range(n)])
    save_figure(fig, path)
    plt.close(fig)
    write_text(f"{path}.pid", str(os.getpid()))


def fail(path):
    raise OutputError(f"cannot write {path}: no space left on device")


def drawn(tmp_path, workers, **kw):
    d = Drawings(workers)
    for k in range(4):
        d.add(draw, tmp_path / f"f{k}.png", k + 3)
    here = d.run(**kw)
    files = {p.name: p.read_bytes() for p in sorted(tmp_path.glob("*.png"))}
    pids = {int((tmp_path / f"f{k}.png.pid").read_text()) for k in range(4)}
    return files, pids, here


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core draws in one process")
def test_two_workers_draw_the_same_files_in_other_processes(tmp_path):
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one, pids_one, _ = drawn(tmp_path / "one", 1)
    two, pids_two, here = drawn(tmp_path / "two", 2, meanwhile=os.getpid)
    assert one.keys() == two.keys() and len(one) == 4
    assert all(one[k] == two[k] for k in one)  # byte for byte
    assert pids_one == {os.getpid()}
    assert os.getpid() not in pids_two and 1 <= len(pids_two) <= 2
    assert here == os.getpid()  # the work meant for this process stayed here


def test_an_error_in_one_figure_is_raised_once_every_figure_has_ended(tmp_path):
    d = Drawings(2)
    d.add(fail, tmp_path / "bad.png")
    d.add(draw, tmp_path / "good.png", 5)
    with pytest.raises(OutputError, match="no space left on device"):
        d.run()
    assert (tmp_path / "good.png").is_file()  # the other call was made, not abandoned


def test_with_another_thread_running_it_draws_here_in_order(tmp_path):
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        _, pids, _ = drawn(tmp_path, 2)
    finally:
        stop.set()
        t.join()
    assert pids == {os.getpid()}


def die_unless_in(path, pid):
    """Dies like a process killed for memory unless it runs in process ``pid``."""
    if os.getpid() != pid:
        os._exit(9)
    draw(path, 4)


def record_stop_handlers(path):
    import signal

    from batter.base.atomic import write_text

    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    default = signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    write_text(path, f"{os.getpid()} {ignored} {default}")


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core draws in one process")
def test_a_drawing_process_that_dies_costs_only_time(tmp_path):
    d = Drawings(2)
    d.add(die_unless_in, tmp_path / "a.png", os.getpid())
    d.add(die_unless_in, tmp_path / "b.png", os.getpid())
    d.run()
    # Both figures were drawn again here, whole.
    for name in ("a.png", "b.png"):
        assert int((tmp_path / f"{name}.pid").read_text()) == os.getpid()
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core draws in one process")
def test_drawing_processes_leave_the_stops_to_the_command(tmp_path):
    d = Drawings(2)
    for k in range(2):
        d.add(record_stop_handlers, tmp_path / f"{k}.txt")
    d.run()
    for k in range(2):
        pid, ignored, default = (tmp_path / f"{k}.txt").read_text().split()
        assert int(pid) != os.getpid() and ignored == "True" and default == "True"
