"""Stopping hopeless trials early: a trial's rollouts run in stages, and after each stage but
the last an Optuna pruner may stop it.

Rollout k of every trial is rolled out under the same draw (common random numbers), so the
rollouts are instances on which two trials compare pair by pair:

* ``wilcoxon`` (Optuna's ``WilcoxonPruner``): each rollout's own cost is reported as the step
  of its index; a trial is pruned once a Wilcoxon signed-rank test on the rollouts it shares
  with the best trial so far says it is worse (p < ``WILCOXON_P``).
* ``halving`` (Optuna's ``SuccessiveHalvingPruner``): the cost of the rollouts so far is
  reported at the step of their count; a trial is pruned unless it is in the best half of the
  trials that reached that stage.
* ``median`` (Optuna's ``MedianPruner``): the cost of the rollouts so far is reported at the
  step of their count; a trial is pruned if it is worse than the median of the trials that
  reached that stage, once ``MEDIAN_STARTUP`` trials have completed.
* ``none``: every trial runs all its rollouts.

A pruned trial is told PRUNED with its partial cost and the stage it stopped at, and counts
against the trial budget like a trial IK pruned.
"""

from __future__ import annotations

import warnings

import optuna

from batter.base.errors import choose

PRUNERS = ("median", "wilcoxon", "halving", "none")
WILCOXON_P = 0.1
"""The signed-rank test's threshold: below it a trial is taken as worse than the best (1)."""
MEDIAN_STARTUP = 30
"""Completed trials before the median pruner stops any: TPE's random start-up trials (trials)."""
MIN_STAGE = 8
"""Fewest rollouts in a first stage: fewer say too little to stop a trial on (rollouts)."""


def stages(rollouts: int, pruner: str) -> list[int]:
    """Cumulative rollout counts after each stage: a quarter, a half, then all (8, 16, 32 of
    32); one stage if there is no pruner or too few rollouts to split."""
    if pruner == "none" or rollouts < 2 * MIN_STAGE:
        return [rollouts]
    first = max(MIN_STAGE, rollouts // 4)
    out = [first]
    if rollouts // 2 > first:
        out.append(rollouts // 2)
    return [*out, rollouts]


def make_pruner(name: str) -> optuna.pruners.BasePruner:
    choose("pruner", name, PRUNERS)
    if name == "wilcoxon":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.pruners.WilcoxonPruner(p_threshold=WILCOXON_P, n_startup_steps=MIN_STAGE)
    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=MEDIAN_STARTUP, n_warmup_steps=0)
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(
            min_resource=MIN_STAGE, reduction_factor=2, min_early_stopping_rate=0
        )
    return optuna.pruners.NopPruner()
