"""The Phantom Premium in MuJoCo: tip pose and velocity, Jacobian, encoder, force output.

Joint coordinates follow the Phantom convention q = (q1, q2, q3) with q3 the absolute forearm
angle; in the MJCF the forearm hangs off an ``elbow`` hinge, so q3 = shoulder + elbow.
Everything is read by name (``models/phantom_premium.xml``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from skillsim.config import SkillsimError, bounded, check_bounds, require
from skillsim.kinematics import inverse, within_limits
from skillsim.resources import model_path

JOINTS = ("yaw", "shoulder", "elbow")
MOTORS = ("motor_yaw", "motor_shoulder", "motor_forearm")
TIP_SITE = "tip"
ORIGIN_SITE = "origin"

#: d(MuJoCo joint angles)/d(Phantom q): yaw = q1, shoulder = q2, elbow = q3 - q2.
_PHANTOM_TO_MUJOCO = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 1.0]])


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
    """Phantom Premium 1.5A limits and encoder model (the datasheet's figures)."""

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


def as_slice(indices: list[int]) -> slice | np.ndarray:
    """A slice for consecutive indices (cheaper to index with on the 1 kHz path)."""
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices)


def load_spec() -> mujoco.MjSpec:
    """The device model as an editable spec (the trainee adds its hand before compiling)."""
    return mujoco.MjSpec.from_file(str(model_path()))


class Device:
    """The Phantom in a compiled model ``model``/``data`` that contains the device MJCF.

    Args:
        model, data: compiled MuJoCo model and its data.
        config: force limit and encoder model.
        rng: generator for the encoder noise.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: DeviceConfig,
        rng: np.random.Generator,
    ) -> None:
        self.model, self.data, self.config, self.rng = model, data, config, rng
        self._qpos_ids = [int(model.joint(j).qposadr[0]) for j in JOINTS]
        self._dof = as_slice([model.joint(j).dofadr[0] for j in JOINTS])
        #: the motors' slice of ``data.ctrl`` (3, N m), the tip site's id, and the
        #: translational Jacobian buffer that ``mj_jacSite`` fills, (3, nv)
        self.motor_slice = as_slice([model.actuator(a).id for a in MOTORS])
        self.tip_id = model.site(TIP_SITE).id
        self.jacp = np.zeros((3, model.nv))
        #: the servo's period, s (one physics step), and the one-pole low-pass of the
        #: differentiated encoder at ``config.velocity_cutoff_hz``
        self._servo_dt = model.opt.timestep
        self._velocity_alpha = 1.0 - np.exp(-2 * np.pi * config.velocity_cutoff_hz * self._servo_dt)
        #: the encoder's filtered velocity at the servo's last reading, (3,) m/s
        self.velocity = np.zeros(3)
        self._last_encoder: np.ndarray | None = None
        # what the scalar servo loop (``skillsim.session``) reads directly, once per step
        #: the tip's true position in MuJoCo's data, a live (3,) view
        self.tip_xpos = data.site_xpos[self.tip_id]
        #: the Jacobian's columns of the yaw, shoulder and elbow joints, and the motors' ctrl
        #: indices (q1, q2, q3 order)
        self.joint_dofs = tuple(model.joint(j).dofadr[0] for j in JOINTS)
        assert isinstance(self.motor_slice, slice), "the motors are declared one after the other"
        self.motor_ids = tuple(range(self.motor_slice.start, self.motor_slice.stop))
        #: the same indices for the compiled servo (``skillsim.kernels.servo_period``): the
        #: tip site, the motors' ctrl (3) and the joints' Jacobian columns (3)
        self.wiring = np.array([self.tip_id, *self.motor_ids, *self.joint_dofs], dtype=np.int64)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        del state["tip_xpos"]  # a view: made anew from the unpickled data
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.tip_xpos = self.data.site_xpos[self.tip_id]

    # --- state -------------------------------------------------------------------------------
    def joint_angles(self) -> np.ndarray:
        """Phantom joint angles (q1, q2, q3), rad."""
        qpos = self.data.qpos.tolist()
        yaw, shoulder, elbow = (qpos[k] for k in self._qpos_ids)
        return np.array([yaw, shoulder, shoulder + elbow])

    def set_joint_angles(self, q: np.ndarray) -> None:
        """Place the arm at Phantom angles ``q`` (3,) rad, at rest, and update kinematics."""
        self.data.qpos[self._qpos_ids] = _PHANTOM_TO_MUJOCO @ np.asarray(q, dtype=float)
        self.data.qvel[self._dof] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def place_tip(self, position: np.ndarray) -> None:
        """Place the arm at rest with its tip at ``position`` (3,) m (closed-form IK)."""
        q = inverse(position)
        if not within_limits(q):
            mm = np.asarray(position) * 1e3
            raise SkillsimError(f"tip position {mm.round(1)} mm is outside the device workspace")
        self.set_joint_angles(q)

    def tip_position(self) -> np.ndarray:
        """True tip position (3,) m (kept for evaluation; the controller sees the encoder)."""
        return self.data.site_xpos[self.tip_id].copy()

    def jacobian(self) -> np.ndarray:
        """d(tip)/d(q1, q2, q3) at the current state, (3, 3) m/rad."""
        mujoco.mj_jacSite(self.model, self.data, self.jacp, None, self.tip_id)
        return self.jacp[:, self._dof] @ _PHANTOM_TO_MUJOCO

    def tip_velocity(self) -> np.ndarray:
        """True tip velocity (3,) m/s."""
        mujoco.mj_jacSite(self.model, self.data, self.jacp, None, self.tip_id)
        return self.jacp @ self.data.qvel

    @property
    def velocity_alpha(self) -> float:
        """The velocity filter's gain per servo step: v <- v + alpha (raw - v)."""
        return float(self._velocity_alpha)

    @property
    def last_encoder(self) -> np.ndarray | None:
        """The servo's last encoder reading, (3,) m; None after a restart."""
        return self._last_encoder

    def continue_servo(self, last_encoder: np.ndarray | None, velocity: np.ndarray) -> None:
        """Take over the state of the servo loop (``skillsim.session``, ``skillsim.batch``)
        after a sample period: its last encoder reading (3,) m (None: none yet) and the
        velocity (3,) m/s, the encoder differentiated over each physics step and low-passed
        (``velocity_alpha``: one pole at ``config.velocity_cutoff_hz``)."""
        self._last_encoder, self.velocity = last_encoder, velocity

    # --- sensing -----------------------------------------------------------------------------
    def encoder_noise(self, steps: int) -> np.ndarray:
        """The sensor noise of the next ``steps`` readings, (steps, 3) m: the same draws, in
        the same order, as ``steps`` calls of :meth:`read_encoder` would take."""
        return self.rng.normal(0.0, self.config.encoder_noise_m, (steps, 3))

    def read_encoder(self) -> np.ndarray:
        """What the controller sees: the tip position quantised to the encoder resolution plus
        white sensor noise, (3,) m."""
        position = self.tip_xpos.tolist()  # on floats: the same arithmetic, no numpy calls
        step = self.config.encoder_resolution_m
        if step > 0:
            position = [round(x / step) * step for x in position]
        noise = self.rng.normal(0.0, self.config.encoder_noise_m, 3).tolist()
        return np.array([x + n for x, n in zip(position, noise, strict=True)])

    def restart_velocity(self) -> None:
        """Forget the encoder history (the servo paused): the servo's next reading starts
        the velocity filter at zero."""
        self._last_encoder = None

    # --- actuation ---------------------------------------------------------------------------
    def apply_force(self, force: np.ndarray) -> np.ndarray:
        """Command the Cartesian tip force ``force`` (3,) N through the motors, tau = J^T F.

        |F| is saturated at ``config.max_force_n`` (direction kept); returns that force, (3,) N.
        This is the only writer of the motor commands: the motors' torque ranges alone would let
        a box of torques through, i.e. more than 8.5 N in some directions. The ranges are sized
        so that any |F| <= 8.5 N passes unclipped in every pose (tests/test_model.py).
        """
        force = np.asarray(force, dtype=float)
        magnitude = math.sqrt(float(force @ force))
        if not np.isfinite(magnitude):
            raise FloatingPointError(f"non-finite device force command {force}")
        if magnitude > self.config.max_force_n:
            force = force * (self.config.max_force_n / magnitude)
        self.data.ctrl[self.motor_slice] = self.jacobian().T @ force
        return force

    def applied_force(self) -> np.ndarray:
        """Tip force (3,) N that the motors' actual torques produce, F = J^-T tau (valid after
        MuJoCo computed the actuator forces, e.g. after ``mj_forward``)."""
        torque = self.data.actuator_force[self.motor_slice]
        return np.linalg.solve(self.jacobian().T, torque)


def motor_torques(jacp, dofs: tuple[int, ...], force) -> tuple:
    """tau = J^T F for the Phantom joints q1, q2, q3, N m: from MuJoCo's translational
    Jacobian rows ``jacp`` (x, y, z rows of nv, m/rad), the joints' columns ``dofs`` and the
    tip force ``force`` (x, y, z, N). J = jacp[:, dofs] @ ``_PHANTOM_TO_MUJOCO``, so
    tau = (g_yaw, g_shoulder - g_elbow, g_elbow) with g = jacp^T F. On Python floats (the
    1 kHz path: ``jacp.tolist()``), or elementwise on arrays: rows (nv, G) and forces (G,)
    give torques (G,) each (a batch of trials, ``skillsim.batch``)."""
    fx, fy, fz = force
    rx, ry, rz = jacp
    a, b, c = dofs
    elbow = rx[c] * fx + ry[c] * fy + rz[c] * fz
    return rx[a] * fx + ry[a] * fy + rz[a] * fz, rx[b] * fx + ry[b] * fy + rz[b] * fz - elbow, elbow
