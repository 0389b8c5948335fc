"""Watch a game in MuJoCo's passive viewer; the 'u' key toggles the robot's user state."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from batter.errors import BatterError
from batter.fsm import Robot
from batter.world.game import Game, GameResult, StepRecord
from batter.world.model import CONTROL_DT

KEY_U = ord("U")


def watch(game: Game, robot: Robot, on_step: Callable[[StepRecord], None]) -> GameResult:
    """Play ``game`` in real time in a window. Needs a display."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise BatterError("--viewer needs a display (DISPLAY is not set); play headless without it")
    import mujoco.viewer

    def key(code: int) -> None:
        if code == KEY_U:
            if robot.state == "user":
                robot.leave_user()
            else:
                robot.enter_user()

    records: list[StepRecord] = []

    def both(r: StepRecord) -> None:
        records.append(r)
        on_step(r)

    try:
        handle = mujoco.viewer.launch_passive(game.model, game.data, key_callback=key)
    except Exception as e:  # no GL context, no window system: one line for the user
        raise BatterError(f"cannot open the viewer: {e}") from None
    with handle as v:
        start = time.perf_counter()

        def paced(r: StepRecord) -> None:
            both(r)
            v.sync()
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
