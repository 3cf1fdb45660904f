"""Batched lock-step trials: N trials with the same number of samples stepped together.

:class:`BatchSession` runs N :class:`~skillsim.session.Session` s (any scenarios, hands,
seeds and policies, one time base) sample by sample:

* the skill transfers that the policies need at a sample run in one call per transfer
  method (``Transfer.guide_batch``; SkillNet judges each window as it would alone);
* on the compiled kernels (``skillsim.kernels``), each guided trial's sample period runs
  compiled, as it does alone; a trial whose policy's servo-rate law has no compiled form,
  and every trial on the Python path, is stepped together with the others like it: the
  encoder, its velocity filter, the impedance law, the force saturation and tau = J^T F are
  numpy over (N, 3) (servo-rate policies add their force trial by trial); MuJoCo steps each
  trial's own data;
* a trial without guidance in a period moves its hand alone (``Session.step_unguided``).

Every trial gives the trace it gives alone, bit for bit: the same random draws in the same
order, and the same float operations (the arithmetic is elementwise; sums and SkillNet run
per trial). ``tests/test_batch.py`` compares a batch with the trials run one by one.
A trial that diverges, or whose policy fails, stops alone and the others go on.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from skillsim.device import motor_torques
from skillsim.policy import GuidancePolicy, Observation, ServoBatch, ServoCommand
from skillsim.session import (
    Ended,
    Session,
    SessionConfig,
    SimulationDiverged,
    TrialLearner,
    servo_law,
)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped :meth:`BatchSession.run`; ``outcomes`` holds each trial's
    complete samples so far (or the error that had stopped it)."""

    def __init__(self, message: str, outcomes: list[Ended]) -> None:
        super().__init__(message)
        self.outcomes = outcomes


class BatchSession:
    """N trials of the haptic loop in lock-step, ready to :meth:`run`.

    Args:
        configs: what to simulate, one per trial; the same ``sim`` time base and number of
            samples for all.
        policies: the trials' guidance policies (default, or None for one: built from its
            config, as :class:`Session` does).
        learners: the trials' learners (:class:`~skillsim.session.TrialLearner`; None: none).
    """

    def __init__(
        self,
        configs: Sequence[SessionConfig],
        policies: Sequence[GuidancePolicy | None] | None = None,
        learners: Sequence[TrialLearner | None] | None = None,
    ) -> None:
        if not configs:
            raise ValueError("a batch needs at least one trial")
        first = configs[0]
        for config in configs:
            if config.sim != first.sim or config.n_samples != first.n_samples:
                raise ValueError(
                    "the trials of a batch share the time base and the number of samples: "
                    f"{config.sim} and {config.n_samples} samples against {first.sim} and "
                    f"{first.n_samples}"
                )
        policies = policies if policies is not None else [None] * len(configs)
        learners = learners if learners is not None else [None] * len(configs)
        self.sessions = [
            Session(c, p, learner)
            for c, p, learner in zip(configs, policies, learners, strict=True)
        ]

    def run(self, progress: Callable[[int, int], None] | None = None) -> list[Ended]:
        """Simulate every trial; one outcome per trial, in order. ``progress(done, total)``
        is called every 30 samples."""
        sessions = self.sessions
        n = sessions[0].config.n_samples
        outcomes: list[Ended | None] = [None] * len(sessions)
        active = []
        for k, session in enumerate(sessions):
            try:
                session.start()
                active.append(k)
            except SimulationDiverged as exc:
                outcomes[k] = exc
        done = 0
        try:
            for i in range(n):
                active = self._sample(i, active, outcomes)
                done = i + 1
                if progress is not None and done % 30 == 0:
                    progress(done, n)
        except KeyboardInterrupt as exc:
            for k in active:
                outcomes[k] = sessions[k].finish(done)
            raise BatchInterrupted(
                f"interrupted at t = {done * sessions[0].config.sim.sample_dt:.3f} s; the "
                f"{done} samples of each trial before it are kept",
                outcomes,
            ) from exc
        if progress is not None:
            progress(n, n)
        for k in active:
            outcomes[k] = sessions[k].finish()
        return outcomes

    def _sample(self, i: int, active: list[int], outcomes: list) -> list[int]:
        """Observe, command and step sample period ``i`` of the ``active`` trials; a trial
        that stops gets its error in ``outcomes``. Returns the trials still running."""
        sessions = self.sessions
        observations = {k: sessions[k].observe(i) for k in active}
        supply_transfers([(sessions[k], observations[k]) for k in active])
        commands = {}
        for k in active:
            try:
                commands[k] = sessions[k].policy_command(observations[k])
            except SimulationDiverged as exc:
                outcomes[k] = exc
        members = list(commands)
        errors = advance_together(
            [sessions[k] for k in members], [i] * len(members), [commands[k] for k in members]
        )
        running = []
        for k, error in zip(members, errors, strict=True):
            if error is None:
                running.append(k)
            else:
                outcomes[k] = error
        return running


def supply_transfers(pending: list[tuple[Session, Observation]]) -> None:
    """Run the skill transfers that the sessions' policies need at these observations in
    one call per transfer method (``Transfer.guide_batch``) and supply each policy its own;
    the policies' commands then use them. A batch that fails supplies nothing: each command
    then transfers alone and fails alone."""
    requests: dict[object, list[tuple[GuidancePolicy, np.ndarray]]] = defaultdict(list)
    for session, observation in pending:
        policy = session.policy
        transfer = getattr(policy, "transfer", None)
        window = None if transfer is None else policy.transfer_window(observation)
        if window is not None:
            requests[transfer.batch_key].append((policy, window))
    for items in requests.values():
        transfer = items[0][0].transfer
        try:
            results = transfer.guide_batch(np.array([window for _, window in items]))
        except FloatingPointError:
            continue
        for (policy, _), result in zip(items, results, strict=True):
            policy.supply(result)


def advance_together(
    sessions: list[Session], indices: list[int], commands: list[ServoCommand]
) -> list[SimulationDiverged | None]:
    """:meth:`Session.advance` of each session through its sample period ``indices[k]``
    under ``commands[k]``, the guided ones stepped together (one time base); each session's
    error (a divergence, a user's policy's failure) or None. A built-in policy's error
    propagates."""
    errors: list[SimulationDiverged | None] = [None] * len(sessions)
    guided: dict[int, np.ndarray] = {}  # session -> its hand's commands, servo in Python
    compiled: set[int] = set()  # the guided sessions stepped alone on the compiled servo
    for k, (session, i, command) in enumerate(zip(sessions, indices, commands, strict=True)):
        hand = session.begin_period(i)
        if not session.guides(command):
            session.step_unguided(hand)
        elif (law := session.compiled_law()) is None:
            guided[k] = hand
        else:
            compiled.add(k)
            try:
                session.step_compiled(i, command, hand, law)
            except SimulationDiverged as exc:
                errors[k] = exc
    if guided:
        stopped = _servo_together(
            [sessions[k] for k in guided],
            [indices[k] for k in guided],
            [commands[k] for k in guided],
            list(guided.values()),
        )
        for k, error in zip(guided, stopped, strict=True):
            errors[k] = error
    for k, (session, i) in enumerate(zip(sessions, indices, strict=True)):
        if errors[k] is None:
            try:
                session.end_period(i, k in guided or k in compiled)
            except SimulationDiverged as exc:
                errors[k] = exc
    return errors


def _servo_together(
    group: list[Session],
    indices: list[int],
    commands: list[ServoCommand],
    hands: list[np.ndarray],
) -> list[SimulationDiverged | None]:
    """One sample period of guided sessions together: ``Session._step_guided`` on (G, 3)
    arrays, the same arithmetic elementwise; each session's error or None."""
    servo = _GroupServo(group, indices, commands, hands)
    for step in range(servo.steps):
        servo.step(step)
    return servo.finish()


class _GroupServo:
    """The state of one sample period of G guided sessions: their servo laws, encoders
    (positions, velocities in (G, 3) arrays, m and m/s) and MuJoCo rows, stepped together."""

    def __init__(
        self,
        group: list[Session],
        indices: list[int],
        commands: list[ServoCommand],
        hands: list[np.ndarray],
    ) -> None:
        self.group, self.indices = group, indices
        sim = group[0].config.sim
        self.steps, self.sim_dt = sim.steps_per_sample, sim.sim_dt
        self.errors: list[SimulationDiverged | None] = [None] * len(group)
        self.alive = np.ones(len(group), dtype=bool)
        self.failed = False
        self._set_laws(commands)
        devices = [s.device for s in group]
        self._set_encoders(devices)
        self._set_mujoco(devices, hands)
        self.failed = False  # since ``live`` was last drawn from ``alive``

    def fail(self, j: int, exc: Exception) -> None:
        """Stop member ``j`` with the error ``exc``; the others go on."""
        self.errors[j] = self.group[j].stopped(self.indices[j], exc)
        self.alive[j], self.failed = False, True

    def _set_laws(self, commands: list[ServoCommand]) -> None:
        """The impedance laws of ``commands`` as (G, 3) rows, and the policies' servo-rate
        laws."""
        law = np.zeros((len(commands), 12))
        for j, command in enumerate(commands):
            try:
                law[j] = servo_law(command)
            except Exception as exc:
                self.fail(j, exc)
        self.stiffness, self.reference = law[:, 0:3], law[:, 3:6]
        self.damping, self.offset = law[:, 6:9], law[:, 9:]
        self.singles, self.batches = _servo_laws(self.group)
        self.timed = any(batch.reads_time for _, batch in self.batches)
        self.times = np.array([s.data.time for s in self.group])

    def _set_encoders(self, devices: list) -> None:
        """Each device's encoder: its noise for the period, resolution, velocity filter,
        force limit and last reading."""
        self.noise = np.stack([d.encoder_noise(self.steps) for d in devices], axis=1)
        resolution = np.array([d.config.encoder_resolution_m for d in devices])[:, None]
        self.quantised = resolution > 0
        self.unit = np.where(self.quantised, resolution, 1.0)
        self.every_quantised = bool(self.quantised.all())
        self.alpha = np.array([d.velocity_alpha for d in devices])[:, None]
        self.limit = np.array([d.config.max_force_n for d in devices])
        self.started = np.array([d.last_encoder is not None for d in devices])[:, None]
        self.every_started = bool(self.started.all())
        self.last = np.array(
            [(0.0, 0.0, 0.0) if d.last_encoder is None else d.last_encoder for d in devices]
        )
        self.velocity = np.array([d.velocity for d in devices])

    def _set_mujoco(self, devices: list, hands: list[np.ndarray]) -> None:
        """Each member's MuJoCo rows: its ctrl row (the motors' torques and the hand's
        command, written at once), Jacobian and tip, and the period's sums."""
        group = self.group
        self.motors, hand = devices[0].motor_slice, group[0].hand_slice
        self.controls = np.zeros((self.steps, len(group), group[0].model.nu))
        self.controls[:, :, hand] = np.stack(hands, axis=1)
        jacobians = np.zeros((len(group), 3, group[0].model.nv))
        self.dofs = devices[0].joint_dofs
        self.trials = [
            (j, s.model, s.data, d.tip_xpos, s.data.ctrl, jacobians[j], d.tip_id)
            for j, (s, d) in enumerate(zip(group, devices, strict=True))
        ]
        self.live = [trial for trial, on in zip(self.trials, self.alive, strict=True) if on]
        self.rows_of = jacobians.transpose(1, 2, 0)  # x, y, z rows of (nv, G), as motor_torques
        self.tip = np.zeros((len(group), 3))
        self.total = np.zeros((len(group), 3))
        self.energy = np.zeros(len(group))
        self.peak = np.array([s.peak_force for s in group])

    def step(self, step: int) -> None:
        """Physics step ``step`` of the period for every live member."""
        encoder = self._read_encoders(step)
        force = self._commanded_force(encoder)
        size = self._saturate(force)
        if self.failed:
            self.live = [trial for trial, on in zip(self.trials, self.alive, strict=True) if on]
            self.failed = False
        self._actuate(step, force, size)

    def _read_encoders(self, step: int) -> np.ndarray:
        """``mj_step1`` and the tip's Jacobian of each live member; their encoder readings
        (G, 3), m, and low-passed velocities."""
        tip = self.tip
        for j, model, data, xpos, _, jacobian, site in self.live:
            mujoco.mj_step1(model, data)  # positions and velocities of this step, fresh
            mujoco.mj_jacSite(model, data, jacobian, None, site)
            tip[j] = xpos
        unit = self.unit
        if self.every_quantised:
            encoder = np.round(tip / unit) * unit + self.noise[step]
        else:
            encoder = np.where(self.quantised, np.round(tip / unit) * unit, tip) + self.noise[step]
        velocity = self.velocity
        update = velocity + self.alpha * ((encoder - self.last) / self.sim_dt - velocity)
        self.velocity = update if self.every_started else np.where(self.started, update, 0.0)
        self.every_started = True
        self.last = encoder
        return encoder

    def _commanded_force(self, encoder: np.ndarray) -> np.ndarray:
        """The impedance law's and the policies' servo-rate forces at ``encoder``, (G, 3), N."""
        velocity = self.velocity
        force = self.stiffness * (self.reference - encoder) - self.damping * velocity + self.offset
        for rows, batch in self.batches:
            force[rows] += batch.force(encoder[rows], velocity[rows], self.times[rows])
        if self.timed:
            self.times = self.times + self.sim_dt  # MuJoCo's clock, advanced by mj_step2
        for j in self.singles:
            if self.alive[j]:
                try:
                    force[j] += self.group[j].policy_servo_force(
                        *encoder[j].tolist(), *velocity[j].tolist()
                    )
                except Exception as exc:
                    self.fail(j, exc)
        return force

    def _saturate(self, force: np.ndarray) -> np.ndarray:
        """``force`` saturated in place at each device's limit, direction kept; its sizes (G,),
        N. A member whose force is not finite stops."""
        size = np.sqrt(np.add.reduce(force * force, axis=1))
        if not np.isfinite(size).all():
            for j in np.flatnonzero(self.alive & ~np.isfinite(size)):
                reason = f"non-finite device force command {force[j].tolist()}"
                self.fail(j, FloatingPointError(reason))
        over = size > self.limit
        if over.any():
            force[over] *= (self.limit[over] / size[over])[:, None]
            size[over] = self.limit[over]
        return size

    def _actuate(self, step: int, force: np.ndarray, size: np.ndarray) -> None:
        """τ = Jᵀ F into each live member's ctrl row, the period's sums, and ``mj_step2``."""
        torques = motor_torques(self.rows_of, self.dofs, force.T)
        self.controls[step, :, self.motors] = np.stack(torques, axis=1)
        self.total += force
        self.energy += np.add.reduce(force * self.velocity, axis=1) * self.sim_dt
        self.peak = np.maximum(self.peak, size)
        rows = self.controls[step]
        for j, model, data, _, ctrl, _, _ in self.live:
            ctrl[:] = rows[j]
            mujoco.mj_step2(model, data)

    def finish(self) -> list[SimulationDiverged | None]:
        """Each session's servo state and trace of the period; each session's error or
        None."""
        for _, batch in self.batches:
            batch.close()
        for j, session in enumerate(self.group):
            session.take_servo(self.last[j].copy(), self.velocity[j].copy(), float(self.peak[j]))
            if self.alive[j]:
                session.trace.device_force[self.indices[j]] = self.total[j] / self.steps
                session.trace.device_energy[self.indices[j]] = self.energy[j]
        return self.errors


def _servo_laws(group: list[Session]) -> tuple[list[int], list[tuple[np.ndarray, ServoBatch]]]:
    """The servo-rate laws of ``group``'s policies: the members whose law runs one by one
    (``Session.policy_servo_force``), and the vectorised ones (the members' rows, a
    :class:`ServoBatch`), one per policy class that has one."""
    classes: dict[type, list[int]] = defaultdict(list)
    for j, session in enumerate(group):
        if session.policy.servo_rate:
            classes[type(session.policy)].append(j)
    singles: list[int] = []
    batches = []
    for cls, members in classes.items():
        batch = cls.servo_batch([group[j].policy for j in members])
        if batch is None:
            singles += members
        else:
            batches.append((np.array(members), batch))
    return singles, batches
