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
