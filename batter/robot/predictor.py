"""Predictors: learn from (time, value) samples, then predict a value at a future time.

``Predictor`` is the interface of the report: ``add_point(t, observation)`` stores one
observation, a mapping from names to numbers, and ``predict(t, name)`` returns the best guess
of ``name`` at time ``t``. ``LinearPredictor`` extrapolates a line; ``SinePredictor`` fits
A sin(B t + C) + D with scipy's ``curve_fit``, warm-started from its cache.

What a predictor answers depends on the samples it was given and on nothing else: its work is
bounded by counted function evaluations, never by a clock, so a game replays bit for bit on a
loaded machine too. ``peek`` and ``predict_cached`` are the read-only queries for observers
(reports, viewers): ``fit`` and ``predict`` may refit, and so change the cache and the refit
allowance that the robot's next decision finds.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

CYCLE_EVALUATIONS = 400
"""Model evaluations one control cycle's fits may spend together.

A count, not a time: a wall-clock deadline made the robot's fits, and so its shots, depend on
how busy the machine was. A warm-started refit converges in a few dozen evaluations and the first
fits of three goalies together in up to about 230; what reaches the bound is a fit that does
not converge (curve_fit spends its ``maxfev`` of 200 on each start), rare and early in a game
while the history is short. An evaluation on the 500-sample window costs about 20 us here with
curve_fit's own work around it, so a cycle that spends all 400 takes 7 to 8 ms (the 8 ms wall
time the bound used to be), well inside the 20 ms control period.
"""


TRIM_PASSES = 3
"""Rounds of trimming a fit's outliers: a fit pulled by heavy-tailed samples cuts its first
trim against the wrong curve, and the next round, against a cleaner fit, cuts better."""


class Predictor(ABC):
    """Keeps a bounded history per name and predicts from it."""

    def __init__(self, window: int) -> None:
        self.window = window
        """Samples kept per name."""
        self._t: dict[str, deque[float]] = {}
        self._v: dict[str, deque[float]] = {}

    def add_point(self, t: float, observation: Mapping[str, float]) -> None:
        """Store ``observation`` (name -> value) seen at time ``t`` (s); NaNs are skipped."""
        for name, value in observation.items():
            if value is None or not math.isfinite(value):
                continue
            self._t.setdefault(name, deque(maxlen=self.window)).append(t)
            self._v.setdefault(name, deque(maxlen=self.window)).append(float(value))

    def shift(self, name: str, delta: float) -> None:
        """Add ``delta`` to every stored value of ``name``: its samples re-expressed under a
        new calibration of the sensor that gave them."""
        values = self._v.get(name)
        if values is not None:
            self._v[name] = deque((v + delta for v in values), maxlen=self.window)

    def history(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self._t.get(name, ())), np.array(self._v.get(name, ()))

    def span(self, name: str) -> float:
        """Seconds between the oldest and newest sample of ``name`` (0 with fewer than two)."""
        times = self._t.get(name)
        return float(times[-1] - times[0]) if times and len(times) > 1 else 0.0

    def count(self, name: str) -> int:
        return len(self._t.get(name, ()))

    @abstractmethod
    def predict(self, t: float, name: str) -> float:
        """Best guess of ``name`` at time ``t`` (s); NaN when it cannot tell yet."""


class LinearPredictor(Predictor):
    """Least-squares line through the last ``window`` samples."""

    def __init__(self, window: int = 10) -> None:
        super().__init__(window)

    def predict(self, t: float, name: str) -> float:
        ts, vs = self.history(name)
        if ts.size == 0:
            return math.nan
        if ts.size == 1 or np.ptp(ts) == 0:
            return float(vs[-1])
        slope, intercept = np.polyfit(ts - ts[-1], vs, 1)
        return float(intercept + slope * (t - ts[-1]))


@dataclass(frozen=True)
class SineFit:
    """A fitted A sin(B t + C) + D."""

    a: float
    """Amplitude (units of the value)."""
    b: float
    """Angular frequency (rad/s)."""
    c: float
    """Phase (rad)."""
    d: float
    """Offset (units of the value)."""
    t_fit: float
    """Time of the newest sample in the fit (s)."""
    rms: float
    """RMS residual of the fit (units of the value)."""
    t_ref: float = 0.0
    """Time origin of the covariance's phase (s)."""
    cov: np.ndarray | None = field(default=None, compare=False, repr=False)
    """Covariance of (A, B, C - B t_ref, D) from the fit's residuals; None if unknown."""

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        return self.a * np.sin(self.b * t + self.c) + self.d

    def std(self, t: np.ndarray) -> np.ndarray:
        """Standard error of the fitted curve at ``t`` (s), from the parameters' covariance
        (the samples' noise propagated through the fit; inf when the fit cannot say)."""
        t = np.asarray(t, dtype=float)
        if self.cov is None:
            return np.full(t.shape, np.inf)
        dt = t - self.t_ref
        phase = self.b * t + self.c
        s, c = np.sin(phase), np.cos(phase)
        jac = np.stack([s, self.a * dt * c, self.a * c, np.ones_like(t)], axis=-1)
        var = np.einsum("...i,ij,...j->...", jac, self.cov, jac)
        return np.sqrt(np.maximum(var, 0.0))

    @property
    def period(self) -> float:
        return 2 * math.pi / abs(self.b)


def _sine(t: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    return a * np.sin(b * t + c) + d


class SinePredictor(Predictor):
    """Fits A sin(B t + C) + D per name, refitting at most every ``refit_every`` seconds.

    * First guesses come from the history itself: the FFT peak (refined by a parabola through
      the peak bins) gives B, the spread gives A and D, the peak bin's phase gives C.
    * Each later fit starts from the cached solution, so it converges in a few iterations.
    * ``maxfev`` bounds each fit's work, and ``cycle_evaluations`` all the fits of one control
      cycle together: once a cycle has evaluated the model that many times, a fit in progress
      is abandoned. When a fit fails, runs out of evaluations, or fits worse than the cached
      one would, the cache stays: a failed fit never loses the last good prediction, and never
      holds up the 50 Hz loop. The bound is counted, not timed, so that the same samples give
      the same fits whatever the machine's load (see ``CYCLE_EVALUATIONS``).
    * Outliers (a heavy-tailed camera) are trimmed: samples more than ``outlier_k`` robust
      standard deviations off the first fit are dropped and the fit is redone once. Bounded
      noise, like the original camera's, never trips it, so such fits are unchanged.
    * Until ``min_span`` seconds of history exist, it predicts with a line.
    """

    def __init__(
        self,
        window: int = 500,
        min_span: float = 1.5,
        refit_every: float = 0.2,
        maxfev: int = 200,
        period_bounds: tuple[float, float] = (1.0, 30.0),
        cycle_evaluations: int = CYCLE_EVALUATIONS,
        outlier_k: float = 4.0,
    ) -> None:
        super().__init__(window)
        self.cycle_evaluations = cycle_evaluations
        """Model evaluations all fits of one control cycle may spend together (1)."""
        self.outlier_k = outlier_k
        self.overruns = 0
        """Fits abandoned when their cycle's evaluations ran out (for diagnostics)."""
        self.min_span = min_span
        self.refit_every = refit_every
        self.maxfev = maxfev
        self.period_bounds = period_bounds
        self.fits: dict[str, SineFit] = {}
        self.failures = 0
        """Fits that raised or were rejected (for diagnostics)."""
        self._fallback = LinearPredictor()
        self._refit_budget = 1
        self._cycle: _Budget | None = None

    def add_point(self, t: float, observation: Mapping[str, float]) -> None:
        super().add_point(t, observation)
        self._fallback.add_point(t, observation)
        self._refit_budget = 1  # one refit per new sample: the fits of several names stagger

    def shift(self, name: str, delta: float) -> None:
        super().shift(name, delta)
        self._fallback.shift(name, delta)
        f = self.fits.get(name)
        if f is not None:  # a constant shift of every sample moves the best fit's offset alone
            self.fits[name] = dataclasses.replace(f, d=f.d + delta)

    def start_cycle(self) -> None:
        """Begin one control cycle: every fit until the next call shares ``cycle_evaluations``,
        so however many names fall due together, a cycle's fitting work stays bounded."""
        self._cycle = _Budget(self.cycle_evaluations)

    def peek(self, name: str) -> SineFit | None:
        """The last fit of ``name`` as it stands (None before the first): never fits and
        changes nothing, so an observer may ask as often as it likes without changing what
        ``fit`` answers next."""
        return self.fits.get(name)

    def predict_cached(self, t: float, name: str) -> float:
        """``predict`` from the last fit alone (the line before the first), read-only as
        ``peek`` is."""
        f = self.fits.get(name)
        if f is None:
            return self._fallback.predict(t, name)
        return float(f(t))

    def fit(self, name: str) -> SineFit | None:
        """The current fit of ``name``, refitting when due; None while history is too short."""
        times = self._t.get(name)
        if times is None or len(times) < 8 or times[-1] - times[0] < self.min_span:
            return None
        cached = self.fits.get(name)
        if cached is not None:
            age = times[-1] - cached.t_fit
            if age < self.refit_every or (self._refit_budget <= 0 and age < 3 * self.refit_every):
                return cached
        self._refit_budget -= 1
        ts, vs = self.history(name)
        guesses = [self._cached_guess(cached)] if cached is not None else []
        guesses.append(self.initial_guess(ts, vs))
        best = None
        clock = self._cycle or _Budget(self.cycle_evaluations)
        if clock.spent:
            return cached  # this cycle's fitting work is spent; the cache serves
        for p0 in guesses:
            try:
                candidate = self._robust_fit(ts, vs, p0, clock)
            except _Overrun:
                self.overruns += 1
                break
            if candidate is not None and (best is None or candidate.rms < best.rms):
                best = candidate
            if best is not None and cached is not None and best.rms < 2 * _noise_floor(vs):
                break
        if best is None:
            self.failures += 1
            return cached
        self.fits[name] = best
        return best

    def predict(self, t: float, name: str) -> float:
        f = self.fit(name)
        if f is None:
            return self._fallback.predict(t, name)
        return float(f(t))

    def initial_guess(self, ts: np.ndarray, vs: np.ndarray) -> tuple[float, float, float, float]:
        """(A, B, C, D) from the FFT of the history resampled on a uniform grid."""
        n = max(64, 4 * len(ts))
        grid = np.linspace(ts[0], ts[-1], len(ts))
        v = np.interp(grid, ts, vs)
        d = float(np.mean(v))
        spec = np.fft.rfft(v - d, n=n)
        freqs = np.fft.rfftfreq(n, d=(grid[1] - grid[0]))
        lo, hi = 1.0 / self.period_bounds[1], 1.0 / self.period_bounds[0]
        band = np.flatnonzero((freqs >= lo) & (freqs <= hi))
        if band.size == 0:
            band = np.arange(1, len(freqs))
        k = int(band[np.argmax(np.abs(spec[band]))])
        if 0 < k < len(spec) - 1:
            m0, m1, m2 = np.abs(spec[k - 1 : k + 2])
            denom = m0 - 2 * m1 + m2
            shift = 0.5 * (m0 - m2) / denom if denom != 0 else 0.0
        else:
            shift = 0.0
        f = max((k + shift) * (freqs[1] - freqs[0]), lo)
        b = 2 * math.pi * f
        a = max(float(np.std(v)) * math.sqrt(2), 1e-6)
        # Phase by least squares on sin/cos at that frequency: exact for a clean sine.
        basis = np.column_stack([np.sin(b * ts), np.cos(b * ts)])
        (s, c), *_ = np.linalg.lstsq(basis, vs - d, rcond=None)
        a = max(math.hypot(s, c), 1e-6)
        return (a, b, math.atan2(c, s), d)

    def _cached_guess(self, f: SineFit) -> tuple[float, float, float, float]:
        return (f.a, f.b, f.c, f.d)

    def _robust_fit(
        self,
        ts: np.ndarray,
        vs: np.ndarray,
        p0: tuple[float, float, float, float],
        clock: _Budget,
    ) -> SineFit | None:
        best = self._fit(ts, vs, p0, clock)
        if best is None:
            return None
        kept = np.ones(len(ts), dtype=bool)
        for _ in range(TRIM_PASSES):
            r = vs - np.asarray(best(ts))
            sigma = 1.4826 * float(np.median(np.abs(r - np.median(r)))) + 1e-9
            keep = np.abs(r) <= self.outlier_k * sigma
            if np.array_equal(keep, kept) or keep.sum() < max(8, len(ts) // 2):
                break
            again = self._fit(ts[keep], vs[keep], (best.a, best.b, best.c, best.d), clock)
            if again is None:
                break
            # The newest time of the whole window, so refits stay due on the same schedule.
            best = dataclasses.replace(again, t_fit=float(ts[-1]))
            kept = keep
        return best

    def _fit(
        self,
        ts: np.ndarray,
        vs: np.ndarray,
        p0: tuple[float, float, float, float],
        clock: _Budget | None = None,
    ) -> SineFit | None:
        b_lo = 2 * math.pi / self.period_bounds[1]
        b_hi = 2 * math.pi / self.period_bounds[0]
        a0, b0, c0, d0 = p0
        if a0 < 0:
            a0, c0 = -a0, c0 + math.pi
        if b0 < 0:
            b0, c0 = -b0, -c0 + math.pi
        b0 = min(max(b0, b_lo * 1.0001), b_hi * 0.9999)
        t_ref = ts[-1]  # fit in time relative to the newest sample: well-conditioned phase
        c_rel = c0 + b0 * t_ref
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", OptimizeWarning)
                # Levenberg-Marquardt without bounds is several times faster than the bounded
                # solver; the frequency bounds are checked on its answer instead.
                model = _sine if clock is None else clock.watch(_sine)
                popt, pcov = curve_fit(
                    model, ts - t_ref, vs, p0=(a0, b0, c_rel, d0), maxfev=self.maxfev
                )
        except (RuntimeError, ValueError, TypeError):
            return None
        a, b, c_rel, d = (float(x) for x in popt)
        if not all(math.isfinite(x) for x in (a, b, c_rel, d)):
            return None
        if a < 0:
            a, c_rel = -a, c_rel + math.pi
        if b < 0:
            b, c_rel = -b, -c_rel + math.pi
        if not b_lo <= b <= b_hi:
            return None
        rms = float(np.sqrt(np.mean((_sine(ts - t_ref, a, b, c_rel, d) - vs) ** 2)))
        c = math.remainder(c_rel - b * t_ref, 2 * math.pi)
        cov = _covariance(pcov, popt)
        return SineFit(a, b, c, d, float(ts[-1]), rms, float(t_ref), cov)


class _Overrun(Exception):
    """A fit ran out of its cycle's evaluations."""


class _Budget:
    """The evaluations a control cycle's fits may still spend, checked at every one."""

    def __init__(self, evaluations: int) -> None:
        self.left = evaluations

    @property
    def spent(self) -> bool:
        return self.left <= 0

    def watch(self, f: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
        def counted(*args: Any) -> np.ndarray:
            if self.left <= 0:
                raise _Overrun
            self.left -= 1
            return f(*args)

        return counted


def _covariance(pcov: np.ndarray, popt: np.ndarray) -> np.ndarray | None:
    """curve_fit's covariance in the sign convention the fit reports (A >= 0, B >= 0), or None
    when it is not finite (a degenerate fit)."""
    cov = np.asarray(pcov, dtype=float)
    if cov.shape != (4, 4) or not np.all(np.isfinite(cov)):
        return None
    # Flipping A's sign (C + pi) or B's (C -> pi - C) flips the sign of that parameter's and
    # C's deviations alike.
    sign = np.ones(4)
    if popt[0] < 0:
        sign[0] = -1.0
    if popt[1] < 0:
        sign[1] = sign[2] = -1.0
    return cov * np.outer(sign, sign)


def _noise_floor(vs: np.ndarray) -> float:
    """A robust scale of sample-to-sample noise (units of the value)."""
    if vs.size < 3:
        return 0.0
    return float(np.median(np.abs(np.diff(vs, 2)))) / math.sqrt(6) * 1.4826 + 1e-9
