"""Is a search's winner good enough to play? Its figures against its target and against the
hand-tuned and shipped strokes for the same target, all under the same noise draws."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from stroke_search.engine.outcomes import RolloutResult
from stroke_search.loop.cost import CostTerms, stroke_cost

ON_TARGET = 0.10
"""A winner may land this far from its target and count as on target (m): less than the
ball's diameter (0.15 m), so the chooser's picture of where the set's strokes go holds."""
SPREADS = 2.0
"""...or within this many of its own spreads of it (1)."""
MIN_SUCCESS = 0.9
"""Least fraction of noisy rollouts that must score for a stroke to be worth playing (1)."""


@dataclass(frozen=True)
class Standing:
    """One stroke measured against the search's target."""

    name: str
    cost: float
    """Total cost against the target (1)."""
    goal_y: float
    """Mean goal-line y (m); NaN if no rollout reached the goal line."""
    goal_std: float
    """Spread (standard deviation) of the goal-line y (m)."""
    success: float
    """Fraction of rollouts that scored (1)."""


def standing(name: str, r: RolloutResult, target_y: float) -> Standing:
    return standing_of(name, stroke_cost(r, target_y))


def standing_of(name: str, c: CostTerms) -> Standing:
    """A stroke's standing from its cost terms, already computed."""
    return Standing(name, c.total, c.mean_y, c.std_y, c.success_rate)


@dataclass(frozen=True)
class Verdict:
    target: str
    target_y: float
    """The target's goal-line y (m)."""
    winner: Standing
    hand: Standing | None
    shipped: Standing | None
    problems: tuple[str, ...]
    """Why the winner is not good enough to play; empty if it is."""
    notes: tuple[str, ...]
    """What a designer should know that does not stop it from playing."""
    advice: str

    @property
    def playable(self) -> bool:
        return not self.problems

    def lines(self) -> list[str]:
        w = self.winner
        head = f"verdict for {w.name} (target {self.target}, y {self.target_y:+.2f} m): " + (
            "good enough to play" if self.playable else "NOT good enough to play"
        )
        # The progress line showed the trials' own costs; say why these differ.
        out = [head, "  measured again from READY, where the robot waits, under fresh noise draws:"]
        out.append(
            f"  winner   {w.name:16s} cost {w.cost:.3f}  goal y {_y(w.goal_y)} ± {w.goal_std:.3f} m"
            f"  success {w.success:.2f}"
        )
        for label, s in (("hand", self.hand), ("shipped", self.shipped)):
            if s is not None:
                out.append(
                    f"  {label:8s} {s.name:16s} cost {s.cost:.3f}  goal y {_y(s.goal_y)} ± "
                    f"{s.goal_std:.3f} m  success {s.success:.2f}"
                )
        out += [f"  - {p}" for p in self.problems]
        out += [f"  note: {n}" for n in self.notes]
        if self.advice:
            out.append(f"  {self.advice}")
        return out

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["playable"] = self.playable
        return _finite(d)


def _y(v: float) -> str:
    return f"{v:+.3f}" if math.isfinite(v) else "  none"


def _finite(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def own_problems(s: Standing, target_y: float) -> tuple[str, ...]:
    """What keeps ``s`` from playing on its own figures, whatever else was measured: it does not
    land on its target (``ON_TARGET`` or ``SPREADS`` spreads) or scores too rarely
    (``MIN_SUCCESS``). The search ranks its candidates by these before their cost, so that a
    cheaper stroke that fails them never displaces one that passes."""
    problems = []
    if not math.isfinite(s.goal_y):
        problems.append("no rollout reached the goal line")
    else:
        off = abs(s.goal_y - target_y)
        allowed = max(ON_TARGET, SPREADS * s.goal_std)
        if off > allowed:
            problems.append(
                f"lands {off:.2f} m off its target (allowed {allowed:.2f} m: "
                f"{ON_TARGET:.2f} m or {SPREADS:g} spreads of {s.goal_std:.3f} m)"
            )
    if s.success < MIN_SUCCESS:
        problems.append(
            f"scores in {s.success:.0%} of noisy rollouts (at least {MIN_SUCCESS:.0%} wanted)"
        )
    return tuple(problems)


def judge(
    target: str,
    target_y: float,
    winner: Standing,
    hand: Standing | None,
    shipped: Standing | None,
    trials: int,
    warm_hint: str | None,
) -> Verdict:
    """The verdict on ``winner``; ``warm_hint`` is a table or folder to suggest warm-starting
    from, None if the search began from the best one known."""
    problems, notes = list(own_problems(winner, target_y)), []
    if hand is not None and costs_more(winner.cost, hand.cost):
        w, h = _apart(winner.cost, hand.cost)
        problems.append(f"costs more than the hand-tuned {hand.name} ({w} > {h})")
    behind = shipped is not None and costs_more(winner.cost, shipped.cost)
    if shipped is not None:
        w, s = _apart(winner.cost, shipped.cost)
        if abs(winner.cost - shipped.cost) <= SAME_COST:
            # The shipped stroke itself, re-solved from its parameters: equal but for rounding.
            notes.append(f"as good as the shipped {shipped.name} (cost {shipped.cost:.6f})")
        elif behind:
            notes.append(f"the shipped {shipped.name} is better for this target ({s} < {w})")
        else:
            notes.append(f"better than the shipped {shipped.name} ({w} < {s})")
    advice = ""
    if problems or behind:
        advice = f"try more trials (--trials {max(2 * trials, 500)})" + (
            f" or --warm-start {warm_hint}" if warm_hint else ""
        )
    return Verdict(target, target_y, winner, hand, shipped, tuple(problems), tuple(notes), advice)


SAME_COST = 5e-7
"""Costs this close are one (1), half the sixth decimal they are shown to: a stroke re-solved
from its own parameters differs from its table in the seventh digit or beyond, and a real
improvement is thousands of times more."""


def costs_more(a: float, b: float) -> bool:
    """Whether cost ``a`` is above ``b`` by more than rounding (``SAME_COST``)."""
    return a - b > SAME_COST


def _apart(a: float, b: float) -> tuple[str, str]:
    """Two costs with as many decimals (3 to 6) as it takes to tell them apart: a winner that
    refines its warm start may differ from it in the fourth."""
    for digits in range(3, 7):
        fa, fb = f"{a:.{digits}f}", f"{b:.{digits}f}"
        if fa != fb:
            break
    return fa, fb
