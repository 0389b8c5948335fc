"""Watch a game in MuJoCo's passive viewer; the 'u' key toggles the robot's user state.

The viewer watches and does not touch: it shows a mirror of the game (its own copy of the
model and a data copied from the game's after every control step), because MuJoCo's viewer
writes into what it shows (``launch_passive`` runs ``mj_forward`` on it, a mouse drag writes
forces and poses, its panels edit the model's options). Dragging a body in the window therefore
moves nothing in the game. The one input is the 'u' key, and it takes effect between two
control steps, never during one: the viewer calls back from its own thread.
"""

from __future__ import annotations

import copy
import os
import threading
import time
from collections.abc import Callable

import mujoco

from batter.base.errors import BatterError
from batter.robot.fsm import Robot
from batter.world.game import Game, GameResult, StepRecord
from batter.world.model import CONTROL_DT

KEY_U = ord("U")


def watch(
    game: Game,
    robot: Robot,
    on_step: Callable[[StepRecord], None],
    realtime: bool = True,
) -> GameResult:
    """Play ``game`` in a window, at the speed of the clock unless ``realtime`` is False.
    Needs a display."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise BatterError("--viewer needs a display (DISPLAY is not set); play headless without it")
    import mujoco.viewer as mj_viewer

    toggles = 0
    lock = threading.Lock()

    def key(code: int) -> None:
        nonlocal toggles
        if code == KEY_U:
            with lock:
                toggles += 1

    def apply_keys() -> None:
        nonlocal toggles
        with lock:
            n, toggles = toggles, 0
        for _ in range(n):
            if robot.state == "user":
                robot.leave_user()
            else:
                robot.enter_user()

    shown_model = copy.deepcopy(game.model)
    shown = mujoco.MjData(shown_model)
    mujoco.mj_copyData(shown, game.model, game.data)
    try:
        handle = mj_viewer.launch_passive(shown_model, shown, key_callback=key)
    except Exception as e:  # no GL context, no window system: one line for the user
        raise BatterError(f"cannot open the viewer: {e}") from None
    with handle as v:
        start = time.perf_counter()

        def paced(r: StepRecord) -> None:
            on_step(r)
            with v.lock():
                mujoco.mj_copyData(shown, game.model, game.data)
            v.sync()
            apply_keys()
            if realtime:
                # Pacing only decides when the next step runs, never what it computes.
                lag = r.t - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(min(lag, CONTROL_DT))
            if not v.is_running():
                raise KeyboardInterrupt

        try:
            return game.run(paced)
        except KeyboardInterrupt:
            game.referee.finish(game.t)
            raise
