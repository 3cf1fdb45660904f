"""Self-paced trials: the trainee chooses how fast it moves along the path.

A self-paced scenario (``pace = "self"``, or ``skillsim run --pace self``) asks the trainee to
trace the path's laps and stay within its width W (``timing.width_m``), as fast as it can.
What sets its speed is its own speed-accuracy trade-off:

* **Schmidt's law** (Schmidt, Zelaznik, Hawkins, Frank & Quinn 1979): the spread of a rapid
  movement grows linearly with its mean speed, e(v) = sigma + c v. Here e is the RMS distance
  of the tip from the path, sigma what remains at rest (wander, submovements, tremor) and c
  (s) what each m/s of speed adds (the delayed loop cutting corners, the plan's lag).
* **Staying inside**: the trainee keeps e at ``ACCURACY_SHARE`` of W (RMS W/4: two standard
  deviations inside +-W/2), so it moves at v = (W / 4 - sigma) / c. When sigma is small this
  is the steering law's local form v = W / tau (Accot & Zhai 1997), with tau = 4 c: speed in
  proportion to the path's width, the time constant the hand's own.

The trainee finds its trade-off as people do, by trying: two pilot runs of the hand as it is
(a learner with its current internal model, not learning), unguided, at the scenario's lap
time and at a third of it, give e at two speeds; the line through them gives sigma and c.
Both pilots last the same whole number of laps' time (at least ``PILOT_S``) with the same
seed, so the hand's random motion is the same in both and their difference is the speed's
(common random numbers). The lap time that follows is kept within ``LAP_LIMITS`` of the
scenario's (a hand that cannot keep within W even at rest takes the slowest) and under the
target's speed limit; the trial lasts the laps plus ``HOLD_S`` for the tip to arrive, and its
``task_time_s`` is when the tip comes within W/2 of the path's end.

So task time is a figure of the hand: a shakier or laggier hand moves more slowly, and a
learner whose variability and lag fall with practice speeds up. Parameters (the form of the
law is Schmidt's; the steering law's time constant is not taken from people but from the
simulated hand):

==================  ==============================  ==========
parameter           value                           source
==================  ==============================  ==========
error kept          RMS W/4 (``ACCURACY_SHARE``)    assumption
pilots              the paced lap and a third of    assumption
                    it, 20 s each, one seed
lap limits          0.1-2 x the scenario's lap      assumption
W                   ``timing.width_m``, 5 mm        assumption
hold after the end  2 s (``HOLD_S``)                assumption
==================  ==============================  ==========
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from skillsim import metrics
from skillsim.scenario import MAX_TARGET_SPEED_M_S, PATH_POINTS, Scenario
from skillsim.session import Session, SessionConfig, TrialLearner

#: the RMS distance from the path a self-paced trainee keeps to, as a share of the width W
ACCURACY_SHARE = 0.25
#: the pilots' lap times, as the scenario's lap divided by these
PILOT_SPEEDUPS = (1, 3)
#: each pilot lasts at least this long (whole laps of the slower pilot), s
PILOT_S = 20.0
#: the chosen lap time stays within these multiples of the scenario's lap (an assumption:
#: a hand that cannot keep within the width at rest traces at half the paced speed)
LAP_LIMITS = (0.1, 2.0)
#: time after the target's last lap for the tip to arrive, s
HOLD_S = 2.0


class _Planning:
    """A learner's internal model in a pilot run, without learning: it plans the trial with
    the model as it is (``begin``) and learns nothing from it."""

    def __init__(self, learner: Any) -> None:
        self.learner = learner

    def begin(self, session: Session) -> None:
        session.trainee.set_feedforward(0, self.learner.feedforward(session))

    def observe(self, session: Session, index: int) -> None:
        return None


@dataclasses.dataclass(frozen=True)
class Pace:
    """A trainee's self-chosen pace: its speed-accuracy line e(v) = ``sigma_m`` +
    ``slope_s`` v (from the pilots at ``pilot_speeds_m_s``, errors ``pilot_errors_m``), the
    speed it chose (m/s) and the lap time that gives (s)."""

    sigma_m: float
    slope_s: float
    pilot_speeds_m_s: tuple[float, float]
    pilot_errors_m: tuple[float, float]
    speed_m_s: float
    lap_s: float


def pilot_error(
    config: SessionConfig, lap_s: float, laps: int, seed: int, learner: Any = None
) -> float:
    """RMS distance (m) of the tip from the path in an unguided run of ``config``'s hand on its
    scenario: ``laps`` laps of ``lap_s`` s."""
    task = config.scenario
    pilot_task = dataclasses.replace(
        task, timing=dataclasses.replace(task.timing, laps=laps, pace="self")
    ).retimed(lap_s)
    pilot = dataclasses.replace(
        config,
        scenario=pilot_task,
        guidance="none",
        seed=seed,
        duration_s=max(1.0, pilot_task.timing.duration_s),
    )
    planning: TrialLearner | None = None if learner is None else _Planning(learner)
    trace = Session(pilot, learner=planning).run()
    distance = metrics.path_distance(trace.measured, task.path_points(PATH_POINTS))
    return float(np.sqrt(np.mean(distance**2)))


def choose(config: SessionConfig, learner: Any = None) -> Pace:
    """The pace the hand of ``config`` (and ``learner``'s internal model, if any) chooses on
    its scenario: two pilots, Schmidt's line through them, the speed that keeps the error at
    ``ACCURACY_SHARE`` of the width (module docstring)."""
    task = config.scenario
    lap = task.timing.duration_s / task.timing.laps
    length = task.lap_length()
    seed = int(np.random.SeedSequence([config.seed, 7]).generate_state(1)[0])
    slow_laps = max(1, math.ceil(PILOT_S / lap - 1e-9))
    laps = [lap / speedup for speedup in PILOT_SPEEDUPS]
    errors = [
        pilot_error(config, lap / speedup, slow_laps * speedup, seed, learner)
        for speedup in PILOT_SPEEDUPS
    ]
    speeds = [length / lap_s for lap_s in laps]
    slope = (errors[1] - errors[0]) / (speeds[1] - speeds[0])
    sigma = errors[0] - slope * speeds[0]
    fastest = max(lap * LAP_LIMITS[0], _fastest_lap(task, lap))
    slowest = lap * LAP_LIMITS[1]
    allowed = ACCURACY_SHARE * task.timing.width_m - sigma
    if slope <= 0:  # no cost of speed was measured: as fast as allowed
        lap_s = fastest
    elif allowed <= 0:  # not even at rest within the width: as slow as allowed
        lap_s = slowest
    else:
        lap_s = min(slowest, max(fastest, length * slope / allowed))
    return Pace(
        sigma_m=sigma,
        slope_s=slope,
        pilot_speeds_m_s=(speeds[0], speeds[1]),
        pilot_errors_m=(errors[0], errors[1]),
        speed_m_s=length / lap_s,
        lap_s=lap_s,
    )


def _fastest_lap(task: Scenario, lap: float) -> float:
    """The shortest lap time (s) at which the target stays under its speed limit (the
    scenario's time law scales with the lap time)."""
    times = np.linspace(0.0, min(2 * lap, task.timing.duration_s), 4001)
    speed = np.linalg.norm(np.diff(task.target(times), axis=0), axis=1) / np.diff(times)
    return lap * float(speed.max()) / (0.95 * MAX_TARGET_SPEED_M_S)


def self_paced(config: SessionConfig, learner: Any = None) -> tuple[SessionConfig, Pace]:
    """``config`` (of a self-paced scenario) as its trainee paces it, and the pace: the
    scenario retimed to the chosen lap, the trial lasting the laps plus ``HOLD_S``."""
    pace = choose(config, learner)
    task = config.scenario.retimed(pace.lap_s)
    duration = task.timing.duration_s + HOLD_S
    return dataclasses.replace(config, scenario=task, duration_s=duration), pace
