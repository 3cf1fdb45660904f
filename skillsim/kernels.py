"""Compiled kernels of the 1 kHz loop and of the skill transfer's descent (numba).

The sample period of a trial is tens of physics steps, and on the Python path each step
costs a few interpreter calls (``mj_step``, or ``mj_step1``, the servo arithmetic,
``mj_jacSite`` and ``mj_step2``) beside MuJoCo's own work. The kernels here run a whole
period in machine code: they call MuJoCo's C functions (``mj_step``, ``mj_step1``,
``mj_step2``, ``mj_jacSite``) in the ``libmujoco`` that the ``mujoco`` package loaded, on the
same ``mjModel``/``mjData`` (``MjModel._address``), and do the servo's arithmetic on doubles
in the same order as the Python path, with no fast-math: the result is the Python path's bit
for bit (``tests/test_kernels.py`` compares both on fixed seeds).

The Python path stays the reference (``skillsim.session``, ``skillsim.batch``,
``skillsim.transfer``). The kernels are used where numba is installed, unless
``$SKILLSIM_KERNELS`` is ``python`` (or :func:`use` says otherwise); numba is imported when
a kernel is first needed (:func:`enabled`), not with skillsim. Compiled code is cached
on disk by numba (``$NUMBA_CACHE_DIR``, else beside this file or in the user's cache), so
they are compiled once per install (about 5 s) and later processes load them in a fraction
of a second.

What runs compiled:

* :func:`hand_period`: a period with the motors off (only the hand's commands change);
* :func:`servo_period`: a period under a servo command, F = K (r - x_enc) - B v_enc + f,
  with the encoder (quantised, noisy), its low-passed velocity, the force saturation and
  tau = J^T F; plus the servo-rate law of ``skill`` guidance (``SERVO_SKILL``);
* :func:`descend`: the ``skill`` transfer's projected gradient steps at one bound (the
  minimum-jerk gradient and the projection on the per-sample ball).

A policy whose servo-rate law has no compiled form (``canceller``, ``fixture``, a user's
policy) runs on the Python path.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import threading
from pathlib import Path

import numpy as np

#: ``$SKILLSIM_KERNELS=python`` keeps every run on the reference path
ENVIRONMENT = "SKILLSIM_KERNELS"

#: the servo-rate laws with a compiled form (``servo_period``'s ``law``)
SERVO_NONE, SERVO_SKILL = 0, 1
#: what a compiled servo-rate law keeps between periods (``SkillGuidance``'s state)
SKILL_STATE = (
    "active",
    "voluntary_x",
    "voluntary_y",
    "voluntary_z",
    "reference_x",
    "reference_y",
    "reference_z",
    "tank",
    "novice_prob",
    "voluntary_alpha",
    "damping",
    "stiffness_x",
    "stiffness_y",
    "stiffness_z",
    "has_spring",
    "capacity",
)

_chosen: bool | None = None
_built = False
_building = threading.Lock()


def available() -> bool:
    """Whether the kernels can run here (numba installed; imported only when a kernel is
    first needed, :func:`enabled`)."""
    return importlib.util.find_spec("numba") is not None


def use(compiled: bool | None) -> None:
    """Run on the compiled kernels (True), on the Python path (False), or by the default rule
    (None: compiled where numba is installed and ``$SKILLSIM_KERNELS`` is not ``python``)."""
    global _chosen
    if compiled and not available():
        raise RuntimeError("the compiled kernels need numba: pip install numba")
    _chosen = compiled


def enabled() -> bool:
    """Whether the loop runs on the compiled kernels now (see :func:`use`); the first time
    it does, the kernels are made ready (numba imported, compiled or loaded from its cache)."""
    if _chosen is not None:
        on = _chosen
    else:
        on = available() and os.environ.get(ENVIRONMENT, "").strip().lower() != "python"
    if on and not _built:
        _build()
    return on


def _library() -> ctypes.CDLL:
    """The ``libmujoco`` that the ``mujoco`` package loaded (loading it again gives the same
    library: one copy of MuJoCo in the process). Imported here, not with the module: the
    skill transfer uses the kernels and stays apart from the simulator."""
    import mujoco

    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    candidates += sorted(folder.glob("mujoco*.dll"))
    if not candidates:
        raise RuntimeError(f"no MuJoCo library in {folder}")
    return ctypes.CDLL(str(candidates[0]))


def _address(library: ctypes.CDLL, name: str) -> int:
    """The address of C function ``name`` of ``library``."""
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value


class MuJoCoCalls:
    """The addresses of the C functions the kernels call (passed to them as integers, so
    that numba can cache the compiled code across processes)."""

    def __init__(self) -> None:
        library = _library()
        self.step = _address(library, "mj_step")
        #: what :func:`servo_period` calls: mj_step1, mj_step2, mj_jacSite
        self.servo = np.array(
            [_address(library, name) for name in ("mj_step1", "mj_step2", "mj_jacSite")],
            dtype=np.int64,
        )


_calls: MuJoCoCalls | None = None


def calls() -> MuJoCoCalls:
    """The C functions' addresses, looked up once."""
    global _calls
    if _calls is None:
        _calls = MuJoCoCalls()
    return _calls


def _call_model_data(function, model, data):
    """Replaced by its intrinsic in :func:`_build` (the kernels only run compiled)."""
    raise RuntimeError("the kernels run compiled: skillsim.kernels.enabled() builds them")


_call_jac_site = _call_model_data


def hand_period(step, model, data, hand_ctrl, rows):
    """Step ``rows`` (steps, 3) physics steps, each with the hand actuators' commands
    ``hand_ctrl`` (a (3,) view of ``data.ctrl``) set to its row: ``Session.step_unguided``."""
    for k in range(rows.shape[0]):
        hand_ctrl[0] = rows[k, 0]
        hand_ctrl[1] = rows[k, 1]
        hand_ctrl[2] = rows[k, 2]
        _call_model_data(step, model, data)


def servo_period(  # noqa: PLR0913 (a kernel takes flat arrays, not objects)
    functions, model, data, tip, jacp, ctrl, hand_ctrl, wiring, servo_law, rows, noise, law,
    servo, encoder, skill, totals,
):  # fmt: skip
    """One sample period under a servo command: ``Session._step_guided`` on doubles.

    ``functions``: the addresses of mj_step1, mj_step2, mj_jacSite (``MuJoCoCalls.servo``);
    ``model``, ``data``: the addresses of mjModel and mjData; ``tip``: the tip site's (3,)
    view of ``data.site_xpos``; ``jacp``: the (3, nv) buffer of ``mj_jacSite``; ``ctrl``,
    ``hand_ctrl``: ``data.ctrl`` and the hand's (3,) view of it; ``wiring``:
    ``Device.wiring``; ``servo_law``: ``SERVO_*``; ``rows``, ``noise``: the hand's commands
    and the encoder noise, (steps, 3) m; ``law``: ``session.servo_law``'s 12 floats;
    ``servo``: resolution m, filter gain, force limit N, sim_dt s, whether the encoder has a
    last reading (in and out); ``encoder``: last reading m and velocity m/s (in and out);
    ``skill``: ``SKILL_STATE`` (in and out); ``totals``: the forces' sum N and the energy J
    (out), the peak force N (in and out), and on failure the force command in [0:3].
    Returns -1, or the step whose force command was not finite (stopped after its
    mj_step1, where the Python path raises)."""
    step1, step2, jac_site = functions[0], functions[1], functions[2]
    sim_dt, limit, started = servo[3], servo[2], servo[4] > 0.0
    tx = ty = tz = energy = 0.0
    peak, failed = totals[4], -1
    for k in range(rows.shape[0]):
        _call_model_data(step1, model, data)
        ex, ey, ez = _read_encoder(tip, noise, k, servo[0])
        if started:
            _filter_velocity(encoder, ex, ey, ez, servo[1], sim_dt)
        else:
            encoder[3], encoder[4], encoder[5] = 0.0, 0.0, 0.0
            started = True
        encoder[0], encoder[1], encoder[2] = ex, ey, ez
        vx, vy, vz = encoder[3], encoder[4], encoder[5]
        fx, fy, fz = _impedance(law, ex, ey, ez, vx, vy, vz)
        if servo_law == SERVO_SKILL:
            px, py, pz = _skill_force(skill, ex, ey, ez, vx, vy, vz, sim_dt)
            fx, fy, fz = fx + px, fy + py, fz + pz
        size = np.sqrt(fx * fx + fy * fy + fz * fz)
        if not np.isfinite(size):
            totals[0], totals[1], totals[2] = fx, fy, fz
            failed = k
            break
        if size > limit:
            scale = limit / size
            fx, fy, fz, size = fx * scale, fy * scale, fz * scale, limit
        _call_jac_site(jac_site, model, data, jacp.ctypes.data, wiring[0])
        _motor_torques(jacp, ctrl, wiring, fx, fy, fz)
        tx, ty, tz = tx + fx, ty + fy, tz + fz
        energy += (fx * vx + fy * vy + fz * vz) * sim_dt
        peak = max(peak, size)
        hand_ctrl[0], hand_ctrl[1], hand_ctrl[2] = rows[k, 0], rows[k, 1], rows[k, 2]
        _call_model_data(step2, model, data)
    servo[4] = 1.0 if started else 0.0
    if failed < 0:
        totals[0], totals[1], totals[2] = tx, ty, tz
    totals[3], totals[4] = energy, peak
    return failed


def _read_encoder(tip, noise, k, resolution):
    """The encoder at step ``k``: the tip (3,) m quantised to ``resolution`` (0: none), plus
    that step's noise."""
    ex, ey, ez = tip[0], tip[1], tip[2]
    if resolution > 0:
        ex = np.rint(ex / resolution) * resolution
        ey = np.rint(ey / resolution) * resolution
        ez = np.rint(ez / resolution) * resolution
    return ex + noise[k, 0], ey + noise[k, 1], ez + noise[k, 2]


def _filter_velocity(encoder, ex, ey, ez, alpha, dt):
    """The encoder differentiated over the step from its last reading ``encoder[0:3]`` and
    low-passed into ``encoder[3:6]`` (gain ``alpha``)."""
    encoder[3] = encoder[3] + alpha * ((ex - encoder[0]) / dt - encoder[3])
    encoder[4] = encoder[4] + alpha * ((ey - encoder[1]) / dt - encoder[4])
    encoder[5] = encoder[5] + alpha * ((ez - encoder[2]) / dt - encoder[5])


def _impedance(law, ex, ey, ez, vx, vy, vz):
    """F = K (r - x_enc) - B v_enc + f of ``law`` (K, r, B, f: 3 each), N."""
    fx = law[0] * (law[3] - ex) - law[6] * vx + law[9]
    fy = law[1] * (law[4] - ey) - law[7] * vy + law[10]
    fz = law[2] * (law[5] - ez) - law[8] * vz + law[11]
    return fx, fy, fz


def _motor_torques(jacp, ctrl, wiring, fx, fy, fz):
    """tau = J^T F into the motors' ``ctrl`` (``device.motor_torques``, the same order)."""
    m0, m1, m2, da, db, dc = wiring[1], wiring[2], wiring[3], wiring[4], wiring[5], wiring[6]
    elbow = jacp[0, dc] * fx + jacp[1, dc] * fy + jacp[2, dc] * fz
    ctrl[m0] = jacp[0, da] * fx + jacp[1, da] * fy + jacp[2, da] * fz
    ctrl[m1] = jacp[0, db] * fx + jacp[1, db] * fy + jacp[2, db] * fz - elbow
    ctrl[m2] = elbow


def _skill_force(state, ex, ey, ez, vx, vy, vz, dt):
    """``SkillGuidance.servo_force`` and its energy tank on ``state`` (``SKILL_STATE``)."""
    if state[0] == 0.0:
        return 0.0, 0.0, 0.0
    alpha, damping, novice = state[9], state[10], state[8]
    ux = state[1] + alpha * (vx - state[1])
    uy = state[2] + alpha * (vy - state[2])
    uz = state[3] + alpha * (vz - state[3])
    state[1], state[2], state[3] = ux, uy, uz
    state[4], state[5], state[6] = state[4] + ux * dt, state[5] + uy * dt, state[6] + uz * dt
    fx, fy, fz = damping * (ux - vx), damping * (uy - vy), damping * (uz - vz)
    if state[14] != 0.0:
        fx = fx + state[11] * (state[4] - ex)
        fy = fy + state[12] * (state[5] - ey)
        fz = fz + state[13] * (state[6] - ez)
    fx, fy, fz = novice * fx, novice * fy, novice * fz
    tank = state[7]
    power = fx * vx + fy * vy + fz * vz
    if power * dt > tank:
        speed2 = vx * vx + vy * vy + vz * vz
        allowed = tank / dt
        if speed2 > 1e-300:
            cut = (power - allowed) / speed2
            fx, fy, fz = fx - cut * vx, fy - cut * vy, fz - cut * vz
            power = allowed
    state[7] = min(state[15], max(0.0, tank - power * dt))
    return fx, fy, fz


def descend(x, centre, jerk, step, bound, count):
    """``count`` projected gradient steps of the ``skill`` transfer on one window, in place:
    x <- P(x - step grad J(x) / jerk), grad J = 2 D3^T D3 x along time, P the projection of
    every point into the ball of radius ``bound`` around ``centre``'s point
    (``transfer._jerk_gradient`` and ``transfer._project``, the same operations in the same
    order). ``x`` and ``centre`` (T, 3) mm, ``jerk`` ||D3 N||^2 and ``step`` 1 / Lipschitz."""
    length = x.shape[0]
    last = length - 4  # the last index of the third differences
    third = np.zeros((length - 3, 3))
    for _ in range(count):
        for t in range(length - 3):
            for a in range(3):
                d0 = x[t + 1, a] - x[t, a]
                d1 = x[t + 2, a] - x[t + 1, a]
                d2 = x[t + 3, a] - x[t + 2, a]
                third[t, a] = (d2 - d1) - (d1 - d0)
        for t in range(length):
            squared = 0.0
            for a in range(3):
                total = 0.0  # D3^T D3 x, summed in numpy's order: offsets 0, 1, 2, 3
                if t <= last:
                    total += -1.0 * third[t, a]
                if 1 <= t <= last + 1:
                    total += 3.0 * third[t - 1, a]
                if 2 <= t <= last + 2:
                    total += -3.0 * third[t - 2, a]
                if t >= 3:
                    total += 1.0 * third[t - 3, a]
                moved = (x[t, a] - step * ((2.0 * total) / jerk)) - centre[t, a]
                squared += moved * moved
                x[t, a] = moved  # the step, relative to N until the norm is known
            scale = min(1.0, bound / max(np.sqrt(squared), 1e-300))
            for a in range(3):
                x[t, a] = centre[t, a] + x[t, a] * scale


def _build() -> None:
    """Import numba and replace this module's kernels (plain Python until then) by their
    compiled dispatchers: cached on disk, no fast-math (IEEE arithmetic, in the order
    written), the GIL released while a kernel runs (each session steps its own mjData:
    threads run side by side). Two intrinsics call C functions at addresses passed as
    integers."""
    global _built, _call_model_data, _call_jac_site, _skill_force, _read_encoder
    global _filter_velocity, _impedance, _motor_torques, hand_period, servo_period, descend
    with _building:
        if _built:
            return
        import numba
        from llvmlite import ir
        from numba import types
        from numba.extending import intrinsic

        word = ir.IntType(64)

        @intrinsic
        def call_model_data(typingctx, function, model, data):
            """``function(model, data)``: a ``void f(const mjModel*, mjData*)``."""
            signature = types.void(function, model, data)  # integers: i64 in LLVM

            def codegen(context, builder, sig, args):
                address, m, d = args
                kind = ir.FunctionType(ir.VoidType(), [word, word])
                builder.call(builder.inttoptr(address, kind.as_pointer()), [m, d])
                return context.get_dummy_value()

            return signature, codegen

        @intrinsic
        def call_jac_site(typingctx, function, model, data, jacp, site):
            """``mj_jacSite(model, data, jacp, NULL, site)``."""
            signature = types.void(function, model, data, jacp, site)

            def codegen(context, builder, sig, args):
                address, m, d, jac, index = args
                kind = ir.FunctionType(ir.VoidType(), [word, word, word, word, ir.IntType(32)])
                site32 = builder.trunc(index, ir.IntType(32))
                null = ir.Constant(word, 0)
                builder.call(
                    builder.inttoptr(address, kind.as_pointer()), [m, d, jac, null, site32]
                )
                return context.get_dummy_value()

            return signature, codegen

        jit = numba.njit(cache=True, nogil=True, error_model="numpy")
        _call_model_data, _call_jac_site = call_model_data, call_jac_site
        _skill_force, _read_encoder = jit(_skill_force), jit(_read_encoder)
        _filter_velocity, _impedance = jit(_filter_velocity), jit(_impedance)
        _motor_torques = jit(_motor_torques)
        hand_period, servo_period, descend = jit(hand_period), jit(servo_period), jit(descend)
        _built = True
