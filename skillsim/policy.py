"""Guidance policies as the loop sees them: the servo commands a policy returns, what it
observes, the :class:`GuidancePolicy` interface, the registry of built-in policies and the
loading of a user's policy (``module:attr`` or a saved policy file).

The built-in policies live in :mod:`skillsim.guidance` and register themselves on import.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import os
import sysconfig
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from skillsim.config import ConfigError, GuidanceConfig, SkillsimError

if TYPE_CHECKING:
    from skillsim.session import Session


@dataclasses.dataclass(frozen=True)
class ForceCommand:
    """Hold the Cartesian tip force ``force`` (3,) N until the next sample."""

    force: np.ndarray


@dataclasses.dataclass(frozen=True)
class ImpedanceCommand:
    """Servo F = K (reference - x_enc) - B v_enc + force every physics step until the next
    sample.

    ``reference`` (3,) m, ``stiffness`` (3,) N/m and ``damping`` (3,) N s/m, diagonal;
    ``force`` (3,) N, an optional feed-forward force added to the law.
    """

    reference: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    force: np.ndarray | None = None


ServoCommand = ForceCommand | ImpedanceCommand


@dataclasses.dataclass(frozen=True)
class Observation:
    """What a policy sees at sample ``index`` (time ``time`` s): the encoder samples so far,
    ``encoder_history`` (index + 1, 3) m, the newest last."""

    index: int
    time: float
    encoder_history: np.ndarray


@dataclasses.dataclass(frozen=True)
class GuidanceStatus:
    """A policy's state at one sample, for the trace: ``reference`` Ĉ[t+1] (3,) m, ``enhanced``
    C[t] (3,) m, ``novice_prob`` (SkillNet's novice probability, the impedance scale ε) and
    ``deviation_m`` (max |C - N| over the enhanced window, m)."""

    reference: np.ndarray
    enhanced: np.ndarray
    novice_prob: float
    deviation_m: float


class GuidancePolicy:
    """Base of every guidance policy. Subclasses override :meth:`command` and, for a law that
    must run at the servo rate (e.g. a tremor canceller on the 1 kHz encoder stream), set
    ``servo_rate = True`` and override :meth:`servo_force`."""

    name = "base"
    servo_rate = False
    #: what the policy did at the last sample (None: no guidance yet); recorded in the trace
    status: GuidanceStatus | None = None

    def reset(self, session: Session) -> None:
        """Called once before the first sample."""
        self.status = None

    def command(self, observation: Observation) -> ServoCommand:
        """The servo command until the next sample."""
        return ForceCommand(np.zeros(3))

    def servo_force(self, encoder: np.ndarray, velocity: np.ndarray, t: float) -> np.ndarray:
        """Extra tip force (3,) N at each physics step, from the encoder (3,) m, its filtered
        velocity (3,) m/s and the time t s."""
        return np.zeros(3)


class NoGuidance(GuidancePolicy):
    """The device outputs no force: the trainee alone."""

    name = "none"

    def __init__(self, config: GuidanceConfig | None = None) -> None:
        self.config = config


#: policy name -> factory taking the :class:`GuidanceConfig`; ``skillsim.guidance`` adds its
#: policies on import (``import skillsim`` does it)
GUIDANCE: dict[str, Callable[[GuidanceConfig], GuidancePolicy]] = {"none": NoGuidance}
#: file suffix -> loader of a saved policy (``path -> factory``); ``skillsim.envs`` adds
#: ``.zip`` (a Stable-Baselines3 model trained on ``skillsim/Guidance-v0``)
POLICY_FILES: dict[str, Callable[[str], Callable[[GuidanceConfig], GuidancePolicy]]] = {}


class FunctionPolicy(GuidancePolicy):
    """A user's function ``function(observation) -> force`` (3,) N as a policy."""

    def __init__(self, function: Callable[[Observation], np.ndarray], name: str) -> None:
        self.function = function
        self.name = name

    def command(self, observation: Observation) -> ServoCommand:
        returned = self.function(observation)
        try:
            force = np.asarray(returned, dtype=float)
        except (TypeError, ValueError):
            force = None
        if force is None or force.shape != (3,):
            raise ConfigError(f"guidance {self.name}: returned {returned!r}, not 3 forces in N")
        return ForceCommand(force)


def is_user_policy(name: str) -> bool:
    """Whether ``name`` names a user's policy: ``module:attr`` or a saved policy file."""
    return ":" in name or Path(name).suffix in POLICY_FILES


def policy_factory(name: str) -> Callable[[GuidanceConfig], GuidancePolicy]:
    """The factory of the guidance policy ``name``: a registered name (``GUIDANCE``),
    ``module:attr`` (a :class:`GuidancePolicy` subclass, built with the
    :class:`GuidanceConfig`, or a function ``observation -> force (3,) N``) or a saved
    policy file (``POLICY_FILES``). Unknown names raise :class:`ConfigError`."""
    if name in GUIDANCE:
        return GUIDANCE[name]
    if Path(name).suffix in POLICY_FILES:
        return POLICY_FILES[Path(name).suffix](name)
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            target = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError, ValueError) as exc:
            raise ConfigError(f"guidance {name!r}: cannot load it ({exc})") from None
        if isinstance(target, type) and issubclass(target, GuidancePolicy):

            def build(config: GuidanceConfig) -> GuidancePolicy:
                try:
                    return target(config)
                except TypeError as exc:
                    raise ConfigError(
                        f"guidance {name!r}: its class must take the GuidanceConfig ({exc})"
                    ) from None
                except SkillsimError:
                    raise
                except Exception as exc:
                    raise ConfigError(
                        f"guidance {name!r}: building it raised {type(exc).__name__}: {exc} "
                        f"at {user_frame(exc, target)}"
                    ) from exc

            return build
        if callable(target):
            return lambda _config: FunctionPolicy(target, name)
        raise ConfigError(f"guidance {name!r}: not a GuidancePolicy subclass or a function")
    raise ConfigError(
        f"guidance: expected one of {', '.join(GUIDANCE)}, module:attr or a policy file "
        f"({', '.join(POLICY_FILES) or 'none registered'}), got {name!r}"
    )


def user_frame(exc: BaseException, source: object) -> str:
    """``file:line`` of the user's code where ``exc`` was raised: the deepest frame in the
    file that defines ``source`` (the policy's class or function), else the deepest outside
    skillsim, the standard library and installed packages, else the deepest outside
    skillsim."""
    frames = traceback.extract_tb(exc.__traceback__)
    try:
        own = inspect.getsourcefile(source)  # type: ignore[arg-type]
    except TypeError:
        own = None
    ours = str(Path(__file__).resolve().parent) + os.sep
    libraries = {sysconfig.get_paths()[k] + os.sep for k in ("stdlib", "purelib", "platlib")}
    tests = (
        lambda f: own is not None and f.filename == own,
        lambda f: not f.filename.startswith((ours, *libraries)),
        lambda f: not f.filename.startswith(ours),
    )
    for test in tests:
        chosen = [f for f in frames if test(f)]
        if chosen:
            return f"{chosen[-1].filename}:{chosen[-1].lineno}"
    return "unknown location" if not frames else f"{frames[-1].filename}:{frames[-1].lineno}"
