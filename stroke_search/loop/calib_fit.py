"""Fit a world's physics to observed ball paths: Optuna's CMA-ES, then scipy's least squares.

1. **Search** (Optuna ``CmaEsSampler``, from our nominal world, seeded): our world's paths are
   not smooth in its parameters (see ``world_paths``: a bounce's outcome jumps with the phase
   of its first contact), so a gradient method started at our values stops in the first dip.
   CMA-ES ranks whole generations, rolled out in one batch each, on the robust cost
   (``CalibrationProblem.robust_cost``).
2. **Polish** (``scipy.optimize.least_squares``, trust region within the bounds) from the best
   candidate, on the stacked residuals, with forward differences of ``step`` in unit space
   (2 % of each range: wide enough to average over the roughness, every column in one batch).
   Its result is kept only if it lowers the cost.
3. **Uncertainty** at the result: the posterior covariance (J^T J / s^2 + I / w^2)^-1 with s^2
   the data residuals' variance and w the prior's width; a bootstrap over shots (resampled
   with replacement, each resample one Gauss-Newton step from the result with the same
   Jacobian); the spread of the search's near-best candidates; probes 15 % of the range either
   side, the others held (``probe_sigma``); and the profile interval
   (``calib_profile``: each parameter walked away until the observations object, the others
   fitted again at every step). A parameter's sigma is the largest: in a rough landscape the
   2 % differences see slopes the roughness makes, and only the profile sees how far a
   parameter can go when the others make up for it. A parameter whose sigma exceeds
   ``determined_below`` of its range is **undetermined**: the world keeps our value for it
   (or the nearest its interval allows, where that rules ours out), and the others are
   polished again with it there.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import optuna
from scipy.optimize import least_squares

from batter.world.physics import PARAMETERS, WorldPhysics
from stroke_search.loop.calib_problem import (
    PRIOR_WIDTH,
    CalibrationProblem,
    Evaluation,
    from_unit,
    unit_scale,
)
from stroke_search.loop.calib_profile import profiles


@dataclass(frozen=True)
class FitSettings:
    """How hard a calibration looks."""

    trials: int = 320
    """Candidate worlds the CMA-ES search rolls out."""
    population: int = 16
    """Candidates per CMA-ES generation (one batch of rollouts)."""
    width: float = 0.75
    """Half-width in unit space of the box the first CMA-ES stage searches around our world
    (its first step size is a third of it); the second stage searches 0.4 of that."""
    step: float = 0.02
    """Finite-difference step of the polish and of the uncertainty, in unit space."""
    polish_evaluations: int = 16
    """Most residual evaluations of one least-squares polish."""
    bootstrap: int = 200
    """Resamples of the shots for the bootstrap uncertainty."""
    determined_below: float = 0.15
    """Largest sigma, as a fraction of a parameter's range, of a determined parameter."""
    seed: int = 0


@dataclass(frozen=True)
class FittedParameter:
    """One parameter after the fit."""

    name: str
    value: float
    """In the fitted world: the estimate if determined, else our nominal value, or the allowed
    value nearest it where the interval rules ours out (own unit; ``world_values``)."""
    estimate: float
    """What the fit made of it (own unit)."""
    nominal: float
    sigma: float
    """One-sigma uncertainty (own unit): the largest of the five below."""
    sigma_jacobian: float
    """From the posterior covariance (own unit)."""
    sigma_bootstrap: float
    """From the bootstrap over shots (own unit)."""
    sigma_search: float
    """The spread of the search's near-best candidates (own unit)."""
    sigma_probe: float
    """From the cost a step of ``PROBE`` either way adds, the others held (own unit; see
    ``probe_sigma``)."""
    sigma_profile: float
    """The farther end of the profile interval from the estimate (own unit; see
    ``calib_profile``)."""
    interval: tuple[float, float]
    """The profile interval (own unit): the values the observations allow, the others fitted
    again at each; where a side runs to the parameter's bound, the data did not bound it."""
    determined: bool


@dataclass(frozen=True)
class Calibration:
    """What a fit found."""

    parameters: tuple[FittedParameter, ...]
    world: WorldPhysics
    nominal: Evaluation
    """Our world, evaluated on the fitted shots."""
    fitted: Evaluation
    """The fitted world, evaluated on them."""
    singular_values: np.ndarray
    """Of the data Jacobian in unit space over the residuals' sigma (1): a zero one is a
    direction no observation moves."""
    weakest: np.ndarray
    """The unit-space direction of the smallest singular value."""
    residual_sigma: float
    """RMS of the data residuals at the fit (m): camera error and the world's scatter."""
    history: tuple[float, ...]
    """Best robust cost after each CMA-ES generation."""
    evaluations: int
    seconds: float
    settings: FitSettings = field(default_factory=FitSettings)

    def parameter(self, name: str) -> FittedParameter:
        return next(p for p in self.parameters if p.name == name)


class _Cached:
    """Evaluations by unit vector, so least squares' residuals and Jacobian share one."""

    def __init__(self, problem: CalibrationProblem) -> None:
        self.problem = problem
        self._memo: dict[bytes, Evaluation] = {}

    def get(self, u: np.ndarray) -> Evaluation:
        key = np.asarray(u, dtype=float).tobytes()
        if key not in self._memo:
            if len(self._memo) > 64:
                self._memo.clear()
            self._memo[key] = self.problem.evaluate([np.asarray(u, dtype=float)])[0]
        return self._memo[key]


FIRST_STAGE = ("bat_restitution", "floor_friction", "servo_gain")
"""What the search moves first, on its own: how fast the ball leaves the bat (its restitution,
the servo's lag) and how the floor takes it. Each moves the whole path by decimetres; the
others (spin, bounces, softness, rolling) are searched with them afterwards, near there."""
STIFFNESS_STEPS = 16
"""The search tries contact stiffness on this many steps of its log range: worlds that share
one are rolled out in one batch (an engine is built per stiffness). The polish is continuous."""
NEAR_SHOTS = 1.0
"""Candidates whose robust cost is within this many times 1 / (number of fitted shots) of the
best, as a fraction of it, are near-best: their spread is how far the search could not tell
worlds apart. A shot's samples move together (a path is off as a whole), so the shots, not the
samples, are the independent data: losing one shot's worth of fit is the one-sigma step."""


@dataclass(frozen=True)
class SearchOutcome:
    best: Evaluation
    history: tuple[float, ...]
    """Best robust cost after each generation."""
    near_spread: np.ndarray
    """Unit-space standard deviation of the near-best candidates (0 if fewer than 2p)."""


def _snap(problem: CalibrationProblem, u: np.ndarray) -> np.ndarray:
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    if "stiffness" in problem.names:
        i = problem.names.index("stiffness")
        u[i] = round(u[i] * STIFFNESS_STEPS) / STIFFNESS_STEPS
    return u


def _cma(
    problem: CalibrationProblem,
    start: np.ndarray,
    free: list[int],
    trials: int,
    width: float,
    s: FitSettings,
    seen: list[tuple[np.ndarray, float]],
    best: Evaluation,
) -> Evaluation:
    """CMA-ES over coordinates ``free`` of the unit cube, the others at ``start``: it searches
    offsets within +-``width`` of ``start`` (CMA-ES starts at the box's centre, with a sixth of
    its side as step), clipped to the cube. Every candidate is added to ``seen``; the best of
    ``best`` and them is returned."""
    keys = [f"d{i}" for i in free]
    dists: dict[str, optuna.distributions.BaseDistribution] = {
        k: optuna.distributions.FloatDistribution(-width, width) for k in keys
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.CmaEsSampler(
            seed=(s.seed + len(seen)) % 2**32,  # a sampler takes a 32-bit seed
            popsize=s.population,
            warn_independent_sampling=False,
        )
    study = optuna.create_study(sampler=sampler)
    best_cost = problem.robust_cost(best)
    # The start, already evaluated, is the first trial: CMA-ES then knows its space and
    # samples its first generation about the box's centre, which is the start.
    study.enqueue_trial({k: 0.0 for k in keys})
    study.tell(study.ask(dists), problem.robust_cost(problem.evaluate([start])[0]))
    done = 0
    while done < trials:
        asked = [study.ask(dists) for _ in range(min(s.population, trials - done))]
        us = []
        for t in asked:
            u = start.copy()
            u[free] += [t.params[k] for k in keys]
            us.append(_snap(problem, u))
        for t, e in zip(asked, problem.evaluate(us), strict=True):
            c = problem.robust_cost(e)
            study.tell(t, c)
            seen.append((e.u, c))
            if c < best_cost:
                best, best_cost = e, c
        done += len(asked)
    return best


def search(problem: CalibrationProblem, s: FitSettings) -> SearchOutcome:
    """CMA-ES from our nominal world: the first stage's parameters alone, then all of them
    from there with a smaller step; the best candidate seen."""
    first = problem.evaluate([_snap(problem, problem.u0)])[0]
    seen: list[tuple[np.ndarray, float]] = [(first.u, problem.robust_cost(first))]
    best = first
    history: list[float] = []
    p = len(problem.names)
    stage1 = [i for i, n in enumerate(problem.names) if n in FIRST_STAGE]
    budget = s.trials - 1
    if stage1 and len(stage1) < p:
        n1 = budget * 2 // 5
        best = _cma(problem, first.u, stage1, n1, s.width, s, seen, best)
        history.append(problem.robust_cost(best))
        budget -= n1
    width = s.width * (0.4 if stage1 else 1.0)
    best = _cma(problem, best.u, list(range(p)), budget, width, s, seen, best)
    history.append(problem.robust_cost(best))
    costs = np.array([c for _, c in seen])
    near = costs <= costs.min() * (1.0 + NEAR_SHOTS / len(problem.shots))
    spread = (
        np.std([u for (u, _), ok in zip(seen, near, strict=True) if ok], axis=0)
        if near.sum() > p
        else np.zeros(p)
    )
    return SearchOutcome(best, tuple(history), spread)


def polish(problem: CalibrationProblem, start: Evaluation, s: FitSettings) -> Evaluation:
    """Least squares from ``start``; ``start`` itself if that does not lower the cost."""
    cache = _Cached(problem)
    cache._memo[start.u.tobytes()] = start

    def fun(u: np.ndarray) -> np.ndarray:
        return problem.stacked(cache.get(u))

    def jac(u: np.ndarray) -> np.ndarray:
        return problem.jacobian(cache.get(u), s.step)[0]

    sol = least_squares(
        fun,
        start.u,
        jac=jac,
        bounds=(0.0, 1.0),
        method="trf",
        x_scale=1.0,
        max_nfev=s.polish_evaluations,
    )
    end = cache.get(sol.x)
    cost = float(np.sum(problem.stacked(end) ** 2))
    return end if cost < float(np.sum(problem.stacked(start) ** 2)) else start


@dataclass(frozen=True)
class Spread:
    """Unit-space uncertainty at a fit."""

    jacobian: np.ndarray
    bootstrap: np.ndarray
    singular_values: np.ndarray
    weakest: np.ndarray
    s2: float
    """Variance of the data residuals (1)."""


def spread(problem: CalibrationProblem, at: Evaluation, s: FitSettings) -> Spread:
    """Posterior and bootstrap sigmas in unit space (see the module's documentation)."""
    jac, _ = problem.jacobian(at, s.step)
    r = at.residuals
    n, p = len(r), len(problem.names)
    # The data rows only: the penalty rows (the log of each sample's variance) move with the
    # world's scatter, not with how its paths meet the shots, and the sigmas are of the fit.
    jd = jac[:n]
    s2 = float(np.sum(r**2) / max(n - p, 1))
    prior = np.eye(p) / PRIOR_WIDTH**2
    cov = np.linalg.pinv(jd.T @ jd / s2 + prior)
    sig_j = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    shots = problem.shot_of_residual
    n_shots = len(problem.shots)
    rng = np.random.default_rng(s.seed)
    g0 = (at.u - problem.u0) / PRIOR_WIDTH**2
    draws = []
    for _ in range(s.bootstrap):
        w = np.bincount(rng.integers(0, n_shots, n_shots), minlength=n_shots)[shots]
        jw = jd * w[:, None]
        h = jd.T @ jw / s2 + prior
        g = jw.T @ r / s2 + g0
        draws.append(np.clip(at.u - np.linalg.lstsq(h, g, rcond=None)[0], 0.0, 1.0))
    sig_b = np.std(draws, axis=0) if draws else np.zeros(p)
    _, sv, vt = np.linalg.svd(jd / np.sqrt(s2), full_matrices=False)
    return Spread(sig_j, sig_b, sv, vt[-1], s2)


PROBE = 0.15
"""Step, in unit space, of the probes either side of a fit (``probe_sigma``)."""


def probe_sigma(problem: CalibrationProblem, at: Evaluation, s: FitSettings) -> np.ndarray:
    """Unit-space sigma from the residuals' sum of squares (with their sigmas' penalties) in
    worlds ``PROBE`` either side of ``at``, each parameter alone (one batch): with a shot's
    worth of it as one sigma (see ``NEAR_SHOTS``), a quadratic through the probes says
    sigma = PROBE * sqrt(c / (n * d)), c the sum at the fit, n the shots, d the probes' mean
    rise. This is the curvature at the scale of the range, not of the roughness a finite
    difference of 2 % sees: a parameter whose probes rise by less than a shot's worth gets a
    sigma over PROBE, and is undetermined."""
    c0 = float(np.sum(at.residuals**2 + at.penalty))
    us, owner = [], []
    for i in range(len(problem.names)):
        for sign in (-1.0, 1.0):
            u = at.u.copy()
            u[i] += sign * PROBE
            if 0.0 <= u[i] <= 1.0:
                us.append(u)
                owner.append(i)
    rise = np.zeros(len(problem.names))
    count = np.zeros(len(problem.names))
    for i, e in zip(owner, problem.evaluate(us), strict=True):
        rise[i] += max(float(np.sum(e.residuals**2 + e.penalty)) - c0, 0.0)
        count[i] += 1
    d = rise / np.maximum(count, 1)
    n = len(problem.shots)
    with np.errstate(divide="ignore"):
        return np.where(d > 0, PROBE * np.sqrt(c0 / (n * np.maximum(d, 1e-300))), 1.0)


def held_at(p: FittedParameter) -> str:
    """Where an undetermined parameter is held, in words."""
    if math.isclose(p.value, p.nominal, rel_tol=1e-9):  # unit space round trips by an ulp
        return "kept at ours"
    return f"at {p.value:.4g}, the allowed value nearest ours ({p.nominal:.4g})"


def world_values(
    fitted: np.ndarray,
    ours: np.ndarray,
    determined: np.ndarray,
    intervals: list[tuple[float, float]],
) -> np.ndarray:
    """The fitted world's parameters (unit space): a determined one's estimate; an undetermined
    one at ours, or, where its profile interval rules ours out, at the allowed value nearest
    ours. A slow world fitted with 16 draws a stroke gave servo gain 0.22 (true 0.2) allowed
    from 0.1 to 0.28, too wide to call determined, and ours (1.0) put the held-out shots'
    time 0.37 s off: not knowing a value is no licence for one the observations reject."""
    lo = np.array([a for a, _ in intervals], dtype=float)
    hi = np.array([b for _, b in intervals], dtype=float)
    return np.where(determined, fitted, np.clip(ours, lo, hi)).astype(float)


def calibrate(problem: CalibrationProblem, settings: FitSettings | None = None) -> Calibration:
    """Search, polish, judge which parameters the observations determine, polish again."""
    s = settings or FitSettings()
    t0 = time.perf_counter()
    nominal = problem.evaluate([problem.u0])[0]
    found = search(problem, s)
    fitted = polish(problem, found.best, s)
    prof = profiles(problem, fitted, s)
    sp = spread(problem, fitted, s)
    profile = np.array([p.sigma for p in prof])
    probe = probe_sigma(problem, fitted, s)
    sigma_u = np.maximum.reduce([sp.jacobian, sp.bootstrap, found.near_spread, probe, profile])
    determined = sigma_u <= s.determined_below
    u = world_values(fitted.u, problem.u0, determined, [(p.lo, p.hi) for p in prof])
    final = fitted
    if not determined.any():
        final = nominal if np.array_equal(u, problem.u0) else problem.evaluate([u])[0]
    elif not determined.all():
        kept = tuple(n for n, d in zip(problem.names, determined, strict=True) if d)
        sub = problem.restricted(kept, problem.world(u))
        again = polish(sub, sub.evaluate([u[determined]])[0], s)
        u[determined] = again.u
        final = replace(again, u=u)
    params = []
    for i, name in enumerate(problem.names):
        est = from_unit(name, fitted.u[i])
        value = from_unit(name, final.u[i])
        k = unit_scale(name, est)
        params.append(
            FittedParameter(
                name,
                value,
                est,
                PARAMETERS[name].nominal,
                float(sigma_u[i] * k),
                float(sp.jacobian[i] * k),
                float(sp.bootstrap[i] * k),
                float(found.near_spread[i] * k),
                float(probe[i] * k),
                float(profile[i] * k),
                (
                    from_unit(name, prof[i].lo),
                    from_unit(name, prof[i].hi),
                ),
                bool(determined[i]),
            )
        )
    world = final.world
    sigma = tuple((p.name, p.sigma) for p in params)
    world = WorldPhysics(world.contacts, world.servo_gain, sigma)
    return Calibration(
        tuple(params),
        world,
        nominal,
        final,
        sp.singular_values,
        sp.weakest,
        final.rms_m,
        found.history,
        problem.evaluations,
        time.perf_counter() - t0,
        s,
    )
