"""A world's physics as data: the ball's contacts and the servo, read from a physics file.

``batter-calibrate`` fits these to ball paths seen in another world (another simulator, a real
field) and writes a physics file; ``batter-play --physics`` plays in it and
``batter-search --physics`` searches in it. The file is strict JSON:

    {"format": "robot-batter-physics", "version": 1,
     "world": {"contacts": {...ContactParams...}, "servo_gain": 1.0},
     "parameters": {"bat_restitution": {"value": .., "nominal": .., "sigma": .., "unit": "1",
                    "bounds": [lo, hi], "fitted": true, "determined": true}, ...},
     "fit": {...}, "shots": [...], "held_out": {...}}

``world`` is what a game or a rollout is built from. ``parameters`` says, per parameter the
calibration knows, its value in ``world``, our nominal value, its one-sigma uncertainty (in the
parameter's own unit), and whether the observations determined it (an undetermined parameter
keeps its nominal value, or the value nearest it that the observations allow). The rest
records how the fit went; readers here ignore it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import mujoco
import numpy as np

from batter.base.errors import BatterError
from batter.base.reading import read_bytes, strict_json
from batter.world import tx90l
from batter.world.contacts import ContactParams, Surface, restitution_of_damping_ratio

FORMAT = "robot-batter-physics"
VERSION = 1
MAX_FILE_BYTES = 4 << 20
"""Largest physics file read (bytes); one holds a few hundred shots' residuals at most."""

MIN_RESTITUTION = restitution_of_damping_ratio(0.999)
"""Smallest restitution the contact model delivers (0.136): ``contacts.py`` caps the damping
ratio below 1, and a unilateral spring-damper releases the ball at no less than this. A
critically or over-damped contact would need a damping that the 2 ms step makes unstable (a
drop test bounces higher than it fell), so below this every restitution is the same world."""
MAX_STIFFNESS = 60_000.0
"""Stiffest contact (1/s^2) the 2 ms step resolves at every restitution: at 80 000 a drop test
at restitution 0.14 bounces back with 0.35, at 160 000 higher than it fell."""


@dataclass(frozen=True)
class WorldPhysics:
    """The physics a game or a rollout runs in: what a physics file's ``world`` holds."""

    contacts: ContactParams = field(default_factory=ContactParams)
    servo_gain: float = 1.0
    """Factor on every joint's servo gains kp and kd (1): a softer or stiffer servo."""
    sigma: tuple[tuple[str, float], ...] = ()
    """One-sigma uncertainty of each fitted parameter, by name, in its own unit."""

    def uncertainty(self, name: str) -> float:
        """The fitted uncertainty of parameter ``name`` (0 if it was not fitted)."""
        return dict(self.sigma).get(name, 0.0)


@dataclass(frozen=True)
class Parameter:
    """One physical parameter a calibration may fit."""

    name: str
    unit: str
    lo: float
    """Lower bound (in ``unit``)."""
    hi: float
    """Upper bound (in ``unit``)."""
    log: bool
    """Fitted on a log scale (a factor rather than an offset is what is uncertain)."""
    doc: str
    get: Callable[[WorldPhysics], float]
    put: Callable[[WorldPhysics, float], WorldPhysics]

    @property
    def nominal(self) -> float:
        """Our world's value."""
        return self.get(WorldPhysics())

    @property
    def unit_shown(self) -> str:
        """The unit as messages and reports write it beside a value: none for a pure number."""
        return "" if self.unit == "1" else self.unit

    def shown(self, value: float, digits: int = 4) -> str:
        """``value`` with its unit, as messages and reports write it."""
        return f"{value:.{digits}g} {self.unit_shown}".rstrip()


def _surface(which: str, attr: str) -> tuple[Callable[..., float], Callable[..., WorldPhysics]]:
    def get(w: WorldPhysics) -> float:
        return float(getattr(getattr(w.contacts, which), attr))

    def put(w: WorldPhysics, v: float) -> WorldPhysics:
        s = dataclasses.replace(getattr(w.contacts, which), **{attr: float(v)})
        return dataclasses.replace(w, contacts=w.contacts.replace(**{which: s}))

    return get, put


def _contact(attr: str) -> tuple[Callable[..., float], Callable[..., WorldPhysics]]:
    def get(w: WorldPhysics) -> float:
        return float(getattr(w.contacts, attr))

    def put(w: WorldPhysics, v: float) -> WorldPhysics:
        return dataclasses.replace(w, contacts=w.contacts.replace(**{attr: float(v)}))

    return get, put


def _servo() -> tuple[Callable[..., float], Callable[..., WorldPhysics]]:
    def get(w: WorldPhysics) -> float:
        return w.servo_gain

    def put(w: WorldPhysics, v: float) -> WorldPhysics:
        return dataclasses.replace(w, servo_gain=float(v))

    return get, put


PARAMETERS = {
    p.name: p
    for p in (
        Parameter(
            "bat_restitution",
            "1",
            MIN_RESTITUTION,
            0.95,
            False,
            "ball-bat restitution: the ball leaves the paddle at about (1 + e) its speed",
            *_surface("bat", "restitution"),
        ),
        Parameter(
            "bat_friction",
            "1",
            0.05,
            1.5,
            False,
            "ball-bat Coulomb friction: the ball's spin and direction off the paddle",
            *_surface("bat", "friction"),
        ),
        Parameter(
            "floor_restitution",
            "1",
            MIN_RESTITUTION,
            0.95,
            False,
            "ball-floor restitution: how high the ball bounces",
            *_surface("floor", "restitution"),
        ),
        Parameter(
            "floor_friction",
            "1",
            0.05,
            1.5,
            False,
            "ball-floor Coulomb friction: sliding into rolling, and the hit of a ball on the floor",
            *_surface("floor", "friction"),
        ),
        Parameter(
            "rolling",
            "m",
            0.0,
            0.01,
            False,
            "rolling resistance: resisting torque per unit normal force",
            *_contact("rolling"),
        ),
        Parameter(
            "stiffness",
            "1/s^2",
            5000.0,
            MAX_STIFFNESS,
            True,
            "contact stiffness k of every ball contact: its softness (sqrt(k) rad/s)",
            *_contact("stiffness"),
        ),
        Parameter(
            "servo_gain",
            "1",
            0.1,
            2.0,
            True,
            "factor on every servo gain: below 0.3 the paddle lags its setpoints and slows",
            *_servo(),
        ),
    )
}
"""What a calibration can fit, in the order reports list them."""

DEFAULT_PARAMS = ("bat_restitution", "floor_restitution", "floor_friction", "servo_gain")
"""What ``batter-calibrate`` fits unless told otherwise (``--params all`` fits all seven): how
fast the ball leaves the bat (its restitution, the servo's lag) and how the floor takes it.
Bat friction, rolling resistance and contact stiffness stay at our values: nine shots of three
strokes do not pin seven parameters down in a world this chaotic. Over four synthetic worlds
and two draws of their shots never looked at while choosing (shot seeds 21, 22), these four
predicted the held-out strokes' goal-line y to 1.9 cm on the mean (worst 3.7) and their time
to 0.084 s, 5 fits of 8 generalizing, against 4.5 cm (worst 11.3), 0.116 s and 4 of 8 for all
seven (docs/calibration.md)."""


def scale_servo(model: mujoco.MjModel, factor: float) -> None:
    """Multiply the arm's servo gains kp and kd by ``factor``, in place (as noise presets do:
    the ratio kd/kp, and so the velocity feed-forward, stays)."""
    n = tx90l.N_JOINTS
    model.actuator_gainprm[:n, 0] *= factor
    model.actuator_biasprm[:n, 1] *= factor
    model.actuator_biasprm[:n, 2] *= factor


@dataclass(frozen=True)
class PhysicsFile:
    """A physics file as read: the world, and where it came from."""

    world: WorldPhysics
    path: Path
    sha256: str
    """SHA-256 of the file's bytes: what a search and a stroke table record."""
    generalizes: bool | None = None
    """What its calibration found of its held-out shots: whether the fitted world predicts
    them no worse than ours (None: none held out, or not said)."""

    def caveat(self) -> str | None:
        """A note for a user about to play or search in this world, if its fit said so."""
        if self.generalizes is False:
            return (
                f"{self.path}'s calibration predicted its held-out shots worse than our world "
                "does: its values explain its own shots only"
            )
        return None

    @property
    def provenance(self) -> dict[str, str]:
        return {"path": str(self.path), "sha256": self.sha256}


class _Bad(Exception):
    pass


def _fail(why: str) -> NoReturn:
    raise _Bad(why)


def _num(v: object, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v):
        _fail(f"{what} must be a finite number, not {json.dumps(v)[:40]}")
    if not lo <= float(v) <= hi:
        _fail(f"{what} {v} is outside {lo:g}..{hi:g}")
    return float(v)


def _finite(v: int | float) -> bool:
    try:
        return math.isfinite(float(v))
    except OverflowError:  # an integer of hundreds of digits
        return False


def _obj(v: object, what: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        _fail(f"{what} must be an object")
    return v


def contacts_to_json(c: ContactParams) -> dict[str, Any]:
    return dataclasses.asdict(c)


def _only(d: dict[str, Any], known: set[str], where: str) -> None:
    """A field the format does not have is refused, not left at our value: it is a typo, and
    the world would not be the one its file says."""
    extra = set(d) - known
    if extra:
        _fail(f"{where} has unknown fields {sorted(extra)}")


def _contacts(data: object) -> ContactParams:
    d = _obj(data, "world.contacts")
    _only(d, {f.name for f in dataclasses.fields(ContactParams)}, "world.contacts")
    kw: dict[str, Any] = {}
    for name in ("bat", "floor", "goal", "goalie"):
        if name in d:
            s = _obj(d[name], f"world.contacts.{name}")
            _only(s, {"restitution", "friction"}, f"world.contacts.{name}")
            kw[name] = Surface(
                # Below 0.136 the contact is over-damped, and every restitution the same.
                _num(s.get("restitution"), f"{name}.restitution", MIN_RESTITUTION, 1.0),
                _num(s.get("friction"), f"{name}.friction", 0.0, 10.0),
            )
    for name, lo, hi in (
        ("rolling", 0.0, 0.1),
        ("ball_margin", 0.0, 0.01),
        ("robot_margin", 0.0, 0.01),
        ("stiffness", 100.0, 1e7),
        ("friction_timeconst", 0.002, 0.1),
    ):
        if name in d:
            kw[name] = _num(d[name], f"world.contacts.{name}", lo, hi)
    return ContactParams(**kw)


def world_from_json(data: object) -> WorldPhysics:
    """The ``world`` and ``parameters`` of a physics file's JSON; _Bad if malformed."""
    d = _obj(data, "the file")
    if d.get("format") != FORMAT:
        _fail(f"it is not a physics file (format is not {FORMAT!r})")
    version = d.get("version")
    if type(version) is not int or version != VERSION:
        _fail(f"version {version!r} is not {VERSION}")
    w = _obj(d.get("world"), "world")
    _only(w, {"contacts", "servo_gain"}, "world")
    contacts = _contacts(w.get("contacts", {}))
    servo = _num(w.get("servo_gain", 1.0), "world.servo_gain", 0.01, 100.0)
    sigma = []
    for name, entry in _obj(d.get("parameters", {}), "parameters").items():
        if name not in PARAMETERS:
            _fail(f"unknown parameter {name!r}")
        e = _obj(entry, f"parameters.{name}")
        if e.get("fitted", False) is not True:
            continue
        if e.get("sigma") is not None:
            # Noise presets spread draws by it: more than ten times the parameter's whole
            # range says nothing a range does not, and would only be clipped.
            spec = PARAMETERS[name]
            wide = 10.0 * (spec.hi - spec.lo)
            sigma.append((name, _num(e["sigma"], f"parameters.{name}.sigma", 0.0, wide)))
    world = WorldPhysics(contacts, servo, tuple(sigma))
    for name, spec in PARAMETERS.items():
        # What batter-calibrate can fit is what the contact model holds stably at 2 ms (a
        # restitution under 0.136 is over-damped, a stiffness over 60 000 too stiff there).
        v = spec.get(world)
        if not spec.lo * (1 - 1e-9) <= v <= spec.hi * (1 + 1e-9):  # rounding of a fit's bound
            _fail(
                f"its world's {name} {v:g} is outside {spec.lo:g}..{spec.hi:g}, the range "
                "the contact model and batter-calibrate hold"
            )
    for name, entry in d.get("parameters", {}).items():
        value = entry.get("value")
        if value is not None and abs(PARAMETERS[name].get(world) - _num(value, name)) > 1e-9 * max(
            1.0, abs(float(value))
        ):
            _fail(f"parameters.{name}.value {value} is not what world holds")
    return world


def read_physics(path: Path) -> PhysicsFile:
    """Read and check a physics file; a BatterError (one line) if it cannot be used."""
    path = Path(path)
    raw = read_bytes(path, "physics file", MAX_FILE_BYTES)

    try:
        data = strict_json(raw.decode("utf-8"))
        world = world_from_json(data)
        general = _generalizes(data)
    except (ValueError, RecursionError, OverflowError) as e:
        raise BatterError(f"malformed physics file {path}: {e}") from None
    except _Bad as e:
        raise BatterError(f"physics file {path}: {e}") from None
    return PhysicsFile(world, path, hashlib.sha256(raw).hexdigest(), general)


def _generalizes(data: object) -> bool | None:
    """``held_out.generalizes`` of a physics file, if it says (``batter-calibrate``'s)."""
    held = data.get("held_out") if isinstance(data, dict) else None
    if held is None:
        return None
    if not isinstance(held, dict):
        raise _Bad("held_out must be an object")
    said = held.get("generalizes")
    if said is not None and not isinstance(said, bool):
        raise _Bad("held_out.generalizes must be true, false or null")
    return said


def nominal_vector(names: tuple[str, ...]) -> np.ndarray:
    """Our world's values of parameters ``names``."""
    return np.array([PARAMETERS[n].nominal for n in names])


def with_values(names: tuple[str, ...], values: np.ndarray, base: WorldPhysics) -> WorldPhysics:
    """``base`` with parameters ``names`` set to ``values``."""
    w = base
    for n, v in zip(names, values, strict=True):
        w = PARAMETERS[n].put(w, float(v))
    return w
