"""One stroke on its own, from its table: ``batter-play --replay TABLE.json --video FILE``.

The arm rests in the table's own rest pose with the ball settled at its start, as a search's
rollouts begin; then the table's setpoints play, through the same motion queue and servo as a
game, without noise, and the ball rolls on for a while. Goalies are off the field, as in the
search. Each frame is captioned with the time from the decision and the stroke's phase.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from batter.strokes.motion import program_setpoints
from batter.strokes.table import StrokeTable
from batter.world import tx90l
from batter.world.model import (
    BALL_START,
    CONTROL_DT,
    SceneIndex,
    load_model,
    n_substeps,
    servo_ctrl,
)

SETTLE = 2.0
"""Seconds the ball settles before the decision (s), as in the search's rollouts."""
AFTER = 0.6
"""Seconds filmed after the stroke's program ends (s)."""


@dataclass(frozen=True)
class ReplayStep:
    """The world after one control step of a replayed stroke."""

    t: float
    """Time from the decision (s)."""
    phase: str
    """The program's segment: pre_stroke, stroke, pre_recover, recover, or after."""
    touched: bool
    """The paddle has touched the ball by now."""


def phases(table: StrokeTable) -> list[str]:
    """The phase of each control step of the table's program, from its rest pose."""
    out = []
    for seg in table.segments(table.pose("postrecovery")):
        out += [seg.label] * seg.frames
    return out


class Replay:
    """One stroke's program in its own world; ``run`` calls back after every control step."""

    def __init__(self, table: StrokeTable) -> None:
        self.table = table
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self.index = SceneIndex(self.model)

    def run(self, on_step: Callable[[ReplayStep, mujoco.MjData], None]) -> list[ReplayStep]:
        m, d, table = self.model, self.data, self.table
        rest = table.pose("postrecovery")
        n = tx90l.N_JOINTS
        d.qpos[:n] = rest
        d.ctrl[:n] = rest
        a = self.index.ball_qpos
        d.qpos[a : a + 3] = BALL_START
        d.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        d.mocap_pos[:, 2] = -5.0  # goalies off the field
        for _ in range(round(SETTLE / m.opt.timestep)):
            mujoco.mj_step(m, d)
        start = d.qpos[a : a + 2].copy()
        setpoints = program_setpoints(table.segments(rest))
        labels = phases(table)
        still = np.zeros(n)
        steps = []
        touched = False
        for k in range(len(setpoints) + round(AFTER / CONTROL_DT)):
            sp = setpoints[min(k, len(setpoints) - 1)]
            d.ctrl[:n] = servo_ctrl(self.index, sp.q, sp.qd if k < len(setpoints) else still)
            for _ in range(n_substeps(m.opt.timestep)):
                mujoco.mj_step(m, d)
            touched = touched or bool(np.linalg.norm(d.qpos[a : a + 2] - start) > 0.002)
            step = ReplayStep(
                round((k + 1) * CONTROL_DT, 9), labels[k] if k < len(labels) else "after", touched
            )
            on_step(step, d)
            steps.append(step)
        return steps


def caption_lines(table: StrokeTable, step: ReplayStep) -> list[str]:
    contact = "  ball struck" if step.touched else ""
    return [f"{table.name}  t = {step.t:.2f} s  {step.phase}{contact}"]
