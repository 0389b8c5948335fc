"""Write a calibration as a physics file (``batter.world.physics`` reads it back).

Fields beyond what ``batter.world.physics`` reads:

* ``parameters.<name>``: ``value`` (in ``world``), ``estimate`` (what the fit made of it, even
  if undetermined), ``nominal`` (ours), ``sigma`` (one sigma, the largest of
  ``sigma_jacobian``, ``sigma_bootstrap``, ``sigma_search``, ``sigma_probe`` and
  ``sigma_profile``), ``interval`` (the profile interval: the values the observations allow,
  the others fitted again at each), ``unit``, ``bounds``, ``fitted``, ``determined``, ``doc``;
* ``fit``: the observations file and its SHA-256, the stroke directory, the fitted and
  held-out strokes, the settings, the data residuals' RMS before and after (m), the singular
  values of the data Jacobian (unit space, over the residuals' sigma) and the weakest
  direction, evaluations and seconds;
* ``shots``: per observed shot, its stroke, whether it was held out, its observed goal-line
  time and y, and what our world and the calibrated one predict (``null`` where unread);
* ``held_out``: mean and worst absolute goal-line errors of the held-out shots, before and
  after;
* ``held_out_per_stroke``: the same of the held-out strokes, each stroke's shots averaged
  (``calib_holdout.by_stroke``): what the world predicts of a stroke, without the shots'
  own scatter about it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from batter.base.atomic import write_json
from batter.world.physics import FORMAT, PARAMETERS, VERSION, contacts_to_json
from stroke_search.loop.calib_fit import Calibration
from stroke_search.loop.calib_holdout import ShotError, Summary, held_out_per_stroke


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def physics_json(
    c: Calibration,
    errors: list[ShotError],
    held: Summary,
    fit_info: dict[str, Any],
) -> dict[str, Any]:
    fitted = {p.name: p for p in c.parameters}
    params: dict[str, Any] = {}
    for name, spec in PARAMETERS.items():
        f = fitted.get(name)
        entry: dict[str, Any] = {
            "value": spec.get(c.world),
            "nominal": spec.nominal,
            "unit": spec.unit,
            "bounds": [spec.lo, spec.hi],
            "fitted": f is not None,
            "doc": spec.doc,
        }
        if f is not None:
            entry.update(
                estimate=f.estimate,
                sigma=f.sigma,
                sigma_jacobian=f.sigma_jacobian,
                sigma_bootstrap=f.sigma_bootstrap,
                sigma_search=f.sigma_search,
                sigma_probe=f.sigma_probe,
                sigma_profile=f.sigma_profile,
                interval=list(f.interval),
                determined=f.determined,
            )
        else:
            entry.update(estimate=None, sigma=None, determined=None)
        params[name] = entry
    shots = [
        {
            "shot": e.shot,
            "stroke": e.stroke,
            "held_out": e.held_out,
            "observed_t": _num(e.observed_t),
            "observed_y": _num(e.observed_y),
            "before_t": _num(e.before_t),
            "before_y": _num(e.before_y),
            "after_t": _num(e.after_t),
            "after_y": _num(e.after_y),
            "rms_before_m": _num(e.rms_before),
            "rms_after_m": _num(e.rms_after),
        }
        for e in errors
    ]
    return {
        "format": FORMAT,
        "version": VERSION,
        "world": {"contacts": contacts_to_json(c.world.contacts), "servo_gain": c.world.servo_gain},
        "parameters": params,
        "fit": {
            **fit_info,
            "rms_before_m": c.nominal.rms_m,
            "rms_after_m": c.fitted.rms_m,
            "singular_values": [float(v) for v in c.singular_values],
            "weakest_direction": {
                p.name: float(v) for p, v in zip(c.parameters, c.weakest, strict=True)
            },
            "settings": dataclasses.asdict(c.settings),
            "evaluations": c.evaluations,
            "seconds": c.seconds,
        },
        "shots": shots,
        "held_out": _summary(held),
        "held_out_per_stroke": _summary(held_out_per_stroke(errors)),
    }


def _summary(s: Summary) -> dict[str, Any]:
    return {
        **{k: _num(v) if isinstance(v, float) else v for k, v in dataclasses.asdict(s).items()},
        "generalizes": s.generalizes,
    }


def write_physics(path: Path, data: dict[str, Any]) -> None:
    """Strict JSON, whole or not at all."""
    write_json(path, data)
