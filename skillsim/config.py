"""Typed, frozen configuration and its TOML loader.

Every configurable part of the simulation is a frozen dataclass with defaults. TOML tables
override fields; unknown keys and wrong types raise :class:`ConfigError` naming the file and
the key. SI units everywhere (m, s, N, kg); field names carry the unit where it helps.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar


class SkillsimError(Exception):
    """An error caused by user input: the CLI prints its message on one line and exits 2."""


class ConfigError(SkillsimError, ValueError):
    """A malformed or invalid configuration value; the message names the source and key."""


T = TypeVar("T")


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return "an array of numbers"
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _coerce(tp: Any, value: Any, where: str) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in canonical form."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _coerce(args[0], value, where)
    bad = ConfigError(f"{where}: expected {_describe(tp)}, got {value!r}")
    if origin is typing.Literal:
        if value not in typing.get_args(tp):
            raise bad
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise bad
        item_tp = typing.get_args(tp)[0]
        items = tuple(_coerce(item_tp, v, f"{where}[{i}]") for i, v in enumerate(value))
        args = typing.get_args(tp)
        if args[-1] is not Ellipsis and len(items) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} numbers, got {len(items)}")
        return items
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
        return value
    if tp in (bool, str):
        if not isinstance(value, tp):
            raise bad
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return build(tp, value, where)
    raise TypeError(f"unsupported config annotation {tp!r} at {where}")


def field_types(cls: type) -> dict[str, Any]:
    """Resolved type annotations of a config dataclass's fields."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def check_keys(cls: type, data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Validate and coerce the keys of ``data`` against ``cls``'s fields (no construction)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a table of keys, got {data!r}")
    types_ = field_types(cls)
    unknown = sorted(set(data) - set(types_))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (expected one of: {', '.join(sorted(types_))})"
        )
    return {k: _coerce(types_[k], v, f"{where}.{k}") for k, v in data.items()}


def build(cls: type[T], data: Mapping[str, Any], where: str) -> T:
    """Construct config dataclass ``cls`` from a TOML table; errors name ``where`` and the key."""
    values = check_keys(cls, data, where)
    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


def replace(obj: T, where: str, **changes: Any) -> T:
    """``dataclasses.replace`` with the same key and type checks as :func:`build`."""
    values = check_keys(type(obj), changes, where)
    try:
        return dataclasses.replace(obj, **values)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


def bounded(default: Any, low: float, high: float, unit: str = "", *, above: bool = False) -> Any:
    """A config field whose value (each element, for a tuple) lies in [``low``, ``high``]
    (``low`` excluded if ``above``), in ``unit``; checked by :func:`check_bounds`."""
    return dataclasses.field(default=default, metadata={"bounds": (low, high, above), "unit": unit})


def check_bounds(obj: Any) -> None:
    """Check every :func:`bounded` field of the config dataclass ``obj``; the error names the
    field, its range and unit."""
    for f in dataclasses.fields(obj):
        if "bounds" not in f.metadata:
            continue
        low, high, above = f.metadata["bounds"]
        value = getattr(obj, f.name)
        values = value if isinstance(value, tuple) else (value,)
        inside = all((low < v if above else low <= v) and v <= high for v in values)
        unit = f" {f.metadata['unit']}" if f.metadata["unit"] else ""
        each = "each " if isinstance(value, tuple) else ""
        if math.isinf(high):
            span = f"{'more than' if above else 'at least'} {low:g}{unit}"
        elif above:
            span = f"more than {low:g} and at most {high:g}{unit}"
        else:
            span = f"{low:g} to {high:g}{unit}"
        require(inside, f.name, f"{each}{span}", value)


def require(condition: bool, key: str, expectation: str, value: Any) -> None:
    """Raise ``ConfigError("key: expected ..., got ...")`` unless ``condition``."""
    if not condition:
        raise ConfigError(f"{key}: expected {expectation}, got {value!r}")


def load_toml(path: Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file raises :class:`ConfigError`."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None


def to_dict(obj: Any) -> Any:
    """A JSON-ready view of a (nested) config dataclass."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_dict(v) for v in obj]
    return obj


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Time base of the haptic loop.

    ``sim_dt`` is the physics (servo) step, ``sample_dt`` the encoder sampling period that the
    guidance policy and SkillNet see. ``sample_dt / sim_dt`` must be an integer: the default
    1/990 s gives 33 physics steps per 1/30 s sample, the closest integer ratio to the
    Phantom's 1 kHz servo loop (1/1000 s does not divide 1/30 s).
    """

    sim_dt: float = bounded(1.0 / 990.0, 0.0, 0.005, "s", above=True)
    sample_dt: float = bounded(1.0 / 30.0, 0.0, math.inf, "s", above=True)

    def __post_init__(self) -> None:
        check_bounds(self)
        ratio = self.sample_dt / self.sim_dt
        require(
            abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1,
            "sample_dt",
            f"an integer multiple of sim_dt={self.sim_dt!r}",
            self.sample_dt,
        )

    @property
    def steps_per_sample(self) -> int:
        """Physics steps between two encoder samples."""
        return round(self.sample_dt / self.sim_dt)


@dataclasses.dataclass(frozen=True)
class DeviceConfig:
    """Phantom Premium 1.5A limits and encoder model (datasheet figures, design.md §3)."""

    #: saturation of |F| at the tip; at most the 8.5 N peak
    max_force_n: float = bounded(8.5, 0.0, 8.5, "N", above=True)
    #: nominal position resolution, 0.03 mm
    encoder_resolution_m: float = bounded(3e-5, 0.0, math.inf, "m")
    #: white sensor noise, standard deviation per axis
    encoder_noise_m: float = bounded(5e-6, 0.0, math.inf, "m")
    #: first-order filter on the differentiated encoder
    velocity_cutoff_hz: float = bounded(60.0, 0.0, math.inf, "Hz", above=True)

    def __post_init__(self) -> None:
        check_bounds(self)


#: Phantom mass felt at the tip (order of magnitude), kg: enters the hand's stability bound.
DEVICE_MASS_KG = 0.1

#: Physiological ranges of the hand's impedance (design.md §3: M ~ 0.55 kg, B ~ 6.5 N s/m,
#: K ~ 135 N/m rising with grip) and of the correction time constant.
HAND_RANGES: dict[str, tuple[float, float]] = {
    "mass_kg": (0.05, 5.0),
    "damping_ns_m": (0.5, 100.0),
    "stiffness_n_m": (10.0, 2000.0),
    "correction_time_s": (0.05, 5.0),
}


#: the largest RMS displacement amplitude of any component of the hand's motion, m
MAX_AMPLITUDE_M = 0.01


@dataclasses.dataclass(frozen=True)
class HandProfile:
    """Synthetic trainee hand (design.md §3). Defaults: a healthy dominant (right) hand.

    The hand is an endpoint impedance (``mass_kg``, ``damping_ns_m``, ``stiffness_n_m``) that
    pulls the stylus toward the intended point. Displacement amplitudes are RMS of the 3-D
    displacement the involuntary force would cause on the free (unguided) stylus, in m.

    Validation keeps the trainee's own feedback loop stable: a damping ratio of at least 0.15
    and ``correction_time_s >= min_correction_time_s``. Jitter above 15 Hz is real motion of
    the stylus and the 30 Hz encoder samples alias it (e.g. 20 Hz reads as 10 Hz); at the
    default amplitudes it changes the measured tremor energy by about 1-2 %.
    """

    mass_kg: float = bounded(0.55, *HAND_RANGES["mass_kg"], "kg")
    damping_ns_m: float = bounded(6.5, *HAND_RANGES["damping_ns_m"], "N s/m")
    stiffness_n_m: float = bounded(135.0, *HAND_RANGES["stiffness_n_m"], "N/m")
    #: visuomotor feedback delay
    delay_s: float = bounded(0.15, 0.0, 0.5, "s")
    #: time constant of the visual error correction
    correction_time_s: float = bounded(0.45, *HAND_RANGES["correction_time_s"], "s")
    #: accuracy of the internal model of the limb (1 = perfect)
    feedforward_gain: float = bounded(0.9, 0.0, 1.5)
    #: physiological tremor, RMS at the tip
    tremor_amp_m: float = bounded(1.0e-4, 0.0, MAX_AMPLITUDE_M, "m")
    #: centre frequency of the tremor band
    tremor_hz: float = 10.0
    #: width of the tremor band (default 8-12 Hz)
    tremor_bandwidth_hz: float = 4.0
    #: slow (0.05-0.3 Hz) variation of the tremor envelope, RMS (a fraction)
    tremor_modulation: float = bounded(0.3, 0.0, 1.0)
    #: high-frequency jitter, RMS at the tip
    noise_amp_m: float = bounded(1.0e-5, 0.0, MAX_AMPLITUDE_M, "m")
    #: lower and upper edges of the jitter band
    noise_low_hz: float = 13.0
    noise_high_hz: float = 45.0
    #: slow drift of the intended point, RMS
    wander_amp_m: float = bounded(4.0e-4, 0.0, MAX_AMPLITUDE_M, "m")
    #: upper edge of the drift band (from 0.05 Hz)
    wander_high_hz: float = bounded(0.5, 0.05, 2.0, "Hz", above=True)
    #: irregular submovements (1-4 Hz) of the intended point, RMS
    jerk_amp_m: float = bounded(3.0e-4, 0.0, MAX_AMPLITUDE_M, "m")

    def __post_init__(self) -> None:
        check_bounds(self)
        critical = 2 * math.sqrt(self.stiffness_n_m * self.mass_kg)
        require(
            self.damping_ns_m >= 0.15 * critical - 1e-12,
            "damping_ns_m",
            f"a damping ratio of at least 0.15 (arms: 0.2-0.4), i.e. >= {0.15 * critical:.3g} "
            "N s/m for this mass and stiffness",
            self.damping_ns_m,
        )
        require(
            self.correction_time_s >= self.min_correction_time_s - 1e-12,
            "correction_time_s",
            f"at least 1.5 delay_s + 2 (mass_kg + {DEVICE_MASS_KG}) / damping_ns_m = "
            f"{self.min_correction_time_s:.3g} s (else the delayed visual correction oscillates)",
            self.correction_time_s,
        )
        require(
            0 < self.tremor_bandwidth_hz < 2 * self.tremor_hz,
            "tremor_bandwidth_hz",
            "0 < bandwidth < 2 * tremor_hz",
            self.tremor_bandwidth_hz,
        )
        require(
            self.tremor_hz + self.tremor_bandwidth_hz / 2 < 100,
            "tremor_hz",
            "a band below 100 Hz",
            self.tremor_hz,
        )
        require(
            0 < self.noise_low_hz < self.noise_high_hz <= 200,
            "noise_high_hz",
            "0 < noise_low_hz < noise_high_hz <= 200 Hz",
            self.noise_high_hz,
        )

    @property
    def min_correction_time_s(self) -> float:
        """Shortest stable correction time, s: the integral correction must be slower than the
        visual delay (phase margin > 45 deg) plus the decay time 2 M / B of the hand's own
        resonance (M including ~0.1 kg of device mass at the tip)."""
        return 1.5 * self.delay_s + 2.0 * (self.mass_kg + DEVICE_MASS_KG) / self.damping_ns_m

    @property
    def tremor_band_hz(self) -> tuple[float, float]:
        """(low, high) edges of the tremor band, Hz."""
        half = self.tremor_bandwidth_hz / 2
        return (self.tremor_hz - half, self.tremor_hz + half)


@dataclasses.dataclass(frozen=True)
class PaperTransferConfig:
    """The paper's skill transfer (Sec. II-B, Eq. 1-5), implemented literally.

    C starts at N; ``iterations`` gradient steps C <- C - ``step`` dL/dC on
    L = ``alpha`` L_intention + ``beta`` L_skill. The step acts on C in metres: the change per
    step scales with 1/unit^2, so the paper's lambda = 0.1 is only meaningful with its units
    (unknown; design.md §2). ``intention``: "trajectory" = ||C - N||, "latent" = ||f_C - f_N||.
    """

    alpha: float = bounded(1e-3, 0.0, 1e6)
    beta: float = bounded(1e-3, 0.0, 1e6)
    step: float = bounded(0.1, 0.0, 1e6)
    iterations: int = bounded(1, 1, 1000)
    intention: typing.Literal["trajectory", "latent"] = "trajectory"

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclasses.dataclass(frozen=True)
class SkillTransferConfig:
    """The product's skill transfer (``skillsim.transfer``): the minimum-jerk window within a
    growing per-sample deviation bound, judged by SkillNet, toward the mentor's level.

    ``max_deviation_m``: hard bound on |C[t] - N[t]| at every sample, never exceeded.
    ``start_deviation_m``, ``bound_growth``: the first bound tried and the factor between two.
    ``steps_per_bound``: projected gradient steps at each bound before SkillNet judges C.
    ``target_gain_pct``: the expert-probability gain (percentage points) that, with tremor and
    noise energy at or below both N's and the mentor's, stops the descent.
    ``skill_weight``: weight of the Gram skill loss relative to the smoothness prior.
    ``max_iterations``: cap on the gradient steps.
    """

    max_deviation_m: float = bounded(1e-3, 0.0, 0.01, "m", above=True)
    start_deviation_m: float = bounded(5e-5, 0.0, 0.01, "m", above=True)
    bound_growth: float = bounded(1.25, 1.01, 10.0)
    steps_per_bound: int = bounded(10, 1, 1000)
    target_gain_pct: float = bounded(20.0, 0.0, 100.0, "percentage points")
    skill_weight: float = bounded(0.0, 0.0, 1e3)
    max_iterations: int = bounded(300, 1, 10000)

    def __post_init__(self) -> None:
        check_bounds(self)


#: stiffness limit of the guidance spring, N/m (the Phantom's ~3.5 N/mm)
MAX_GUIDANCE_STIFFNESS = 3500.0
#: damping limit of the guidance, N s/m
MAX_GUIDANCE_DAMPING = 100.0


@dataclasses.dataclass(frozen=True)
class GuidanceConfig:
    """Parameters of the guidance policies (``skillsim.guidance``).

    ``stiffness_n_m``: K = diag(kx, ky, kz) of the ``paper`` policy's spring (Eq. 7) and of
    the ``fixture``, N/m.
    ``skill_stiffness_n_m``: the ``skill`` policy's spring toward C, N/m (default none: in
    the tremor band a spring lowers the impedance the tremor meets; see
    ``skillsim.guidance``).
    ``damping_ns_m``: damping of the ``skill`` policy relative to the voluntary velocity
    (the encoder velocity low-passed at ``voluntary_cutoff_hz``), of the ``damping``
    (viscous field) policy and of the ``canceller`` (on the tremor-band velocity), N s/m.
    ``predictor``: Ĉ[t+1] = 2 C[t] - C[t-1] ("extrapolate", Eq. 6) or the median of the last
    ``median_k`` points of C ("median").
    ``mentor``: a name from ``skillsim.mentors`` or the path of a CSV/NPY window.
    ``weights``: the SkillNet checkpoint the policies use ("" = the shipped weights).
    ``update_every``: samples between two transfers of the ``skill`` policy (the reference is
    carried forward in between); the ``paper`` policy transfers on every sample.
    ``min_history_s``: the ``skill`` policy starts once this much motion is recorded (shorter
    windows are the motion so far, mirrored); ``paper`` waits for a full 20 s window.
    ``energy_tank_j``: capacity of the ``skill`` policy's energy tank, J.
    ``voluntary_cutoff_hz``: the ``skill`` policy's voluntary-velocity low-pass, Hz.
    ``canceller_band_hz``: the tremor band the ``canceller`` estimates and opposes, Hz.
    ``fixture_damping_ns_m``: damping of the ``fixture`` spring, N s/m.
    ``random_force_n``: per-axis amplitude of the ``random`` policy's force, N.
    """

    stiffness_n_m: tuple[float, float, float] = bounded(
        (100.0, 100.0, 100.0), 0.0, MAX_GUIDANCE_STIFFNESS, "N/m"
    )
    skill_stiffness_n_m: tuple[float, float, float] = bounded(
        (0.0, 0.0, 0.0), 0.0, MAX_GUIDANCE_STIFFNESS, "N/m"
    )
    damping_ns_m: float = bounded(40.0, 0.0, MAX_GUIDANCE_DAMPING, "N s/m")
    predictor: typing.Literal["extrapolate", "median"] = "extrapolate"
    median_k: int = bounded(5, 1, 60, "samples")
    mentor: str = "squiggly-expert"
    weights: str = ""
    update_every: int = bounded(15, 1, 300, "samples")
    min_history_s: float = bounded(2.0, 0.1, 20.0, "s")
    energy_tank_j: float = bounded(0.02, 0.0, 1.0, "J")
    #: below the tremor band
    voluntary_cutoff_hz: float = bounded(8.0, 0.5, 8.0, "Hz")
    canceller_band_hz: tuple[float, float] = bounded((6.0, 12.0), 0.5, 14.0, "Hz")
    fixture_damping_ns_m: float = bounded(2.0, 0.0, MAX_GUIDANCE_DAMPING, "N s/m")
    random_force_n: float = bounded(1.0, 0.0, 8.5, "N")
    paper: PaperTransferConfig = dataclasses.field(default_factory=PaperTransferConfig)
    skill: SkillTransferConfig = dataclasses.field(default_factory=SkillTransferConfig)

    def __post_init__(self) -> None:
        check_bounds(self)
        low, high = self.canceller_band_hz
        require(low < high, "canceller_band_hz", "a band [low, high] with low < high", (low, high))
