"""Teachers: controllers whose flights a policy imitates before PPO (a profile's ``pretrain``).

A teacher reads the raw observation (docs/conventions.md) and returns actions in the env's units.

- ``ctbr-flip``, scripted: reads the task's layout (entries after it, action or observation
  history, are ignored) and knows the *nominal* vehicle only, as a pilot does.
- ``airframe-hover``, privileged: the geometric controller of :mod:`agilequad.control.geometric`
  holding the hover's setpoint on the airframe this episode draws, its gains set from that
  airframe's time scales; a start for a student that PPO then trains.
- ``pilot``, privileged: a trained pilot that was shown the airframe (``airframe_observation``),
  flying the student's env with the airframe's features put into its observation. The student
  sees only its history and learns to infer what the teacher was told (teacher-student
  distillation, as RAPTOR's foundation policy was made).

Teachers are a starting point for training, not bundled pilots: what ships is the policy made of
their demonstrations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from agilequad.control.flip import FlipSequence
from agilequad.dynamics.actuation import A_GAIN0, A_LATENCY, A_TAU_DOWN, A_TAU_UP
from agilequad.dynamics.params import P_ARM, P_GRAVITY, P_IXX, P_IYY, P_IZZ, P_MASS, P_TORQUE_RATIO
from agilequad.dynamics.rate_control import (
    C_HALF_ARM,
    C_IXX,
    C_IYY,
    C_IZZ,
    C_MAX_THRUST,
    C_TORQUE_RATIO,
    N_CONTROL,
    mix_wrenches,
)
from agilequad.dynamics.rigid_body import body_torques
from agilequad.dynamics.rotations import quaternion_multiply, quaternion_to_rotation_matrix
from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES, curve_command
from agilequad.envs.realism import Realism
from agilequad.errors import ConfigError

Teacher = Callable[[np.ndarray], np.ndarray]
"""Raw observations (N, obs_dim) to actions (N, 4) in env units."""


class CtbrFlip:
    """A flip flown through the ``ctbr`` action mode: the rate-mode flip sequence of
    :mod:`agilequad.control.flip` (climb, spin, level out), recovering with a proportional attitude
    loop to level (``attitude_gain`` 1/s on roll and pitch, 2 1/s on yaw) and a PD altitude loop
    to the target altitude, the collective divided by the tilt's cosine.

    Flies the roll (``axis="roll"``, observed Z-Y-X angles) and the pitch flip (Z-X-Y), either
    direction, one or two turns (the sequence's settings per number of turns were tuned on the
    nominal vehicle, mass ±15 %, 30 ms lag, 20 ms latency, wind and the combined test).
    """

    def __init__(self, sim, climb_mps: float | None = None, lead_rad: float | None = None, pump_g: float | None = None,
                 climb_g: float = 2.8, spin_g: float = 0.3, attitude_gain: float = 8.0,
                 spin_kz: float | None = None, spin_kv: float | None = None) -> None:  # fmt: skip
        if not sim.ctbr:
            raise ConfigError("the ctbr flip teacher flies the ctbr action mode; set env_kwargs action_mode: ctbr")
        self.sequence = FlipSequence(sim, climb_mps, lead_rad, pump_g, climb_g, spin_g, spin_kz, spin_kv)
        self.rate = sim.ctbr_max_rates[self.sequence.axis]
        self.max_collective = 4.0 * sim.max_thrust
        self.k_att = attitude_gain

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        seq = self.sequence
        z, vz = obs[:, 2], obs[:, 5]
        angles = obs[:, 6:9]
        phase = seq.phases(obs)

        # Level hold: drive each observed angle to zero (mod 2 pi), small-angle rates.
        error = -np.angle(np.exp(1j * angles))
        rates = np.empty((len(obs), 3))
        rates[:, 0:2] = self.k_att * error[:, 0:2]
        rates[:, 2] = 2.0 * error[:, 2]
        rates[phase.spinning, seq.axis] = seq.sign * self.rate

        tilt_cos = np.cos(angles[:, 0]) * np.cos(angles[:, 1])
        hold = seq.mass * (seq.g + 6.0 * (seq.target_z - z) - 4.0 * vz) / np.maximum(tilt_cos, 0.3)
        climb = seq.climb_g * (seq.mass * seq.g)
        collective = np.where(phase.climbing, climb, np.where(phase.spinning, phase.spin_collective, hold))
        out = np.empty((len(obs), 4))
        out[:, 0] = np.clip(collective, 0.0, self.max_collective)
        out[:, 1:] = rates
        return out


ESTIMATOR_GAINS = {"position": 0.1, "velocity": 0.2, "attitude": 0.05, "rates": 0.1, "disturbance": 0.02, "spin": 0.02}
"""The airframe-hover teacher's ``estimator`` by default: each is the share of the innovation (the
sensed value less the prediction) that corrects its estimate each step; ``disturbance`` is the share
of the velocity's innovation, per step, that the acceleration's disturbance estimate takes up,
``spin`` (``blind`` only) that of the rates' innovation the angular acceleration's.
Picked by flying the judged airframes under ``realistic`` (docs/notebook/vehicles.md)."""


class ModelEstimator:
    """The state of each drone of a batch estimated from its sensed observations and a model of its
    airframe and motors (privileged: the airframe as drawn this episode and the thrust its motors
    give, as the teacher knows them), with the acceleration's disturbance (wind, gusts, drag, a
    wrong thrust): a fixed-gain filter of the kind a flight controller's estimator is (a
    complementary filter for attitude, e.g. Mahony et al. 2008; a predictor-corrector for the
    rest). Each step it predicts the body rates by Euler's equations from the motors' mean thrust
    over the step, the attitude by those rates, the velocity by the thrust along the mean body z
    axis, gravity and the disturbance, and the position by the mean velocity; then it corrects each
    by its gain's share of the sensed value's difference (:data:`ESTIMATOR_GAINS`)."""

    def __init__(self, sim, gains: dict[str, float], blind: bool = False) -> None:
        self.sim = sim
        self.gains = gains
        self.state = np.zeros((sim.n, 13))
        self.disturbance = np.zeros((sim.n, 3))  # m/s^2
        self._motors = np.zeros((sim.n, 4))  # the motors' thrusts when the last observation was made
        self.blind = blind
        """Model the airframe as built (``nominal``, per drone) and its motors by their nominal lag
        from the thrusts commanded, instead of the airframe as drawn and the motors' actual thrust."""
        self.nominal = sim._packed_params.copy()
        self.motor_share = np.ones(sim.n)  # of the way to the command a nominal motor goes in a step
        self.modelled = np.zeros((sim.n, 4))  # the nominal motors' thrusts
        self.spin = np.zeros((sim.n, 3))  # rad/s^2, blind: the angular acceleration's disturbance

    def start(self, idx: np.ndarray, nominal: np.ndarray, tau: np.ndarray) -> None:
        """Drones ``idx`` at their start, blind: their nominal vehicles (n, P) and motor lags (n,)."""
        self.nominal[idx] = nominal
        self.motor_share[idx] = 1.0 - np.exp(-self.sim.dt / np.maximum(tau, 1e-9))
        self.modelled[idx] = (nominal[:, P_MASS] * nominal[:, P_GRAVITY] / 4.0)[:, None]
        self._motors[idx] = self.modelled[idx]

    def _thrusts(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's parameters (N, P) and the motors' thrusts now (N, 4)."""
        sim = self.sim
        if self.blind:
            self.modelled += self.motor_share[:, None] * (sim.thrusts - self.modelled)
            return self.nominal, self.modelled.copy()
        return sim._packed_params, (sim._real.motors if sim._real is not None else sim.thrusts).copy()

    def __call__(self, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
        """The estimated state (N, 13) after observing ``obs`` (raw, its first 13 entries the sensed
        state); drones ``start`` (at their episodes' start) take their observation as it is."""
        sim, g, dt, x = self.sim, self.gains, self.sim.dt, self.state
        p, motors = self._thrusts()
        f = 0.5 * (self._motors + motors) if sim._real is not None else motors  # ideal: held over the step
        self._motors = motors
        J = p[:, [P_IXX, P_IYY, P_IZZ]]
        w0, q0, v0 = x[:, 10:13], x[:, 6:10], x[:, 3:6]
        torque = np.stack(body_torques.py_func(f.T, p.T), axis=1)
        w = w0 + dt * ((torque - np.cross(w0, J * w0)) / J + self.spin)
        if self.blind:  # the motors' unequal gains and the inertia's draw show as a torque it learns
            self.spin += g["spin"] / dt * (obs[:, 10:13] - w)
        w += g["rates"] * (obs[:, 10:13] - w)
        q = quaternion_multiply(q0, _rotation_quaternion(0.5 * (w0 + w) * dt))
        sensed_q = obs[:, 6:10] * np.where(np.einsum("nq,nq->n", obs[:, 6:10], q) < 0.0, -1.0, 1.0)[:, None]
        q += g["attitude"] * (sensed_q - q)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        z = 0.5 * (quaternion_to_rotation_matrix(q0)[:, :, 2] + quaternion_to_rotation_matrix(q)[:, :, 2])
        accel = z * (f.sum(axis=1) / p[:, P_MASS])[:, None] + self.disturbance
        accel[:, 2] -= p[:, P_GRAVITY]
        v = v0 + dt * accel
        innovation = obs[:, 3:6] - v
        v += g["velocity"] * innovation
        self.disturbance += g["disturbance"] / dt * innovation
        position = x[:, 0:3] + 0.5 * dt * (v0 + v)
        position += g["position"] * (obs[:, 0:3] - position)
        x[:, 0:3], x[:, 3:6], x[:, 6:10], x[:, 10:13] = position, v, q, w
        x[start] = obs[start, :13]
        self.disturbance[start] = 0.0
        self.spin[start] = 0.0
        return x


def _rotation_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) of rotation vectors (N, 3), rad."""
    angle = np.linalg.norm(rotation, axis=1)
    scale = np.where(angle > 1e-12, np.sin(0.5 * angle) / np.maximum(angle, 1e-12), 0.5)
    return np.concatenate([np.cos(0.5 * angle)[:, None], scale[:, None] * rotation], axis=1)


class AirframeHover:
    """The hover's setpoint held by the geometric controller on SO(3) (Lee et al. 2010) through
    motor commands, knowing each drone's airframe as drawn this episode (mass, inertia, arm,
    torque ratio, motor gains, lag and latency, thrust curve: privileged). Its gains come from the
    airframe's time scales: the attitude loop's natural frequency is the least of ``wmax``,
    ``attitude`` / D (D the mean motor time constant plus latency plus half a step) and
    sqrt(α / ``tilt_rad``) (α the angular acceleration the motors' margin around hover gives, so
    that a ``tilt_rad`` error does not saturate them); the position loop's is ``position`` times
    that, damped by ``zeta``, with the hover's error integral (obs[16:19]) at ``integral`` ω³. The
    defaults put the position loop's three poles together at −ω/√3 (ζ = √3/2, integral 1/(3√3)):
    the quickest settling without the slow, lightly damped pair that ζ 0.9 with integral 0.3 gave
    (3.5 cm RMS over the hover's last 2 s on the presets, 2.4-2.5 cm with these and position 0.27
    instead of 0.25; docs/notebook/vehicles.md).

    ``heading``: ``"current"`` holds the heading the drone has (no yaw error, the yaw rate damped),
    so that its answer is a function of what a student observes; ``"start"`` holds the start's
    heading, which the hover's observation does not hold (a student cloning it is taught answers
    it cannot tell apart). ``told_wind``: it is also told the wind and gusts of the last step
    (realism's acceleration, privileged) and meets them: a far better controller under
    ``realistic``, but a student reading its history did not learn its answers (the wind is
    another quantity it cannot see; docs/notebook/vehicles.md), so it is off by default.
    ``observer_s`` τ > 0: instead, it estimates the wind itself and meets its estimate, a
    disturbance observer (e.g. Chen et al. 2016): each step, the velocity's change from its
    observation the step before (sensor noise included) less what gravity and the motors' thrust
    (their actual thrusts, privileged, averaged over the step, along the mean of the two body z axes)
    would have done, low-passed with time constant τ (zero at each start). Wind, gusts, drag and a
    wrong thrust all show in it, from what a student with τ's worth of observation and action
    history also has, but for the motors' state.

    ``max_attitude_error``: the attitude error e_R (|e_R| = sin of the angle about one axis) is
    scaled down to this norm before its gain, so that a large error (the start's 30° and the
    position loop's 40° on top) asks no more angular acceleration than the motors' margin gives
    at ``tilt_rad``: without it, heavy airframes of large inertia saturate their motors, wobble
    and fly off (drawn airframes 91.5 % over 2,000 episodes, 94.8 % at 0.5; of the failures in the
    heaviest quarter, 82 % were such crashes without it).

    ``motor_lead`` k in [0, 1): each motor is commanded f + k τ (f − f_prev) / dt (f the mixer's
    thrust this step and f_prev the last step's, τ the airframe's motor time constant), so that a
    first-order motor follows f with (1 − k) of its lag, and the attitude loop is sized on the
    delay that leaves ((1 − k) τ, the latency and half a step). It lifts the airframes whose
    motors' lag bounds their attitude loop (2,000 drawn airframes 91.5 → 94.0 %, with
    ``max_attitude_error: 0.5`` 95.9 %), not those whose arms' torque does (the held-out camera 94
    → 85-91 %; docs/notebook/vehicles.md). Off by default.

    ``true_state``: it reads the true state instead of the sensed one (privileged, as the
    airframe is): under sensor noise its answers are those of the state the drone is in, which a
    student estimates from its history of noisy observations, rather than answers to each
    sample's noise, which no history predicts (under ``realistic``, with ``observer_s: 0.05`` and
    ``max_attitude_error: 0.5``: drawn airframes 78 → 84 %; docs/notebook/vehicles.md). Off by
    default.

    ``sensed_window`` K > 1: it reads the mean of the K newest sensed observations (the present
    one and K − 1 of the earlier ones the env's ``observation_history`` holds) instead of the
    present one, and sizes its attitude loop on the (K − 1) / 2 steps that lag adds: its answer is
    then a function of what a student holds, and less of each sample's noise (under
    ``realistic``, with the lead, the bound and ``observer_s: 0.05``: drawn airframes 27 % on the
    present observation, 82 % at K = 5, 95 % on the true state; docs/notebook/vehicles.md).

    ``estimator``: it reads the state that :class:`ModelEstimator` estimates from the sensed one
    and its model of the airframe and motors (privileged), and meets the estimator's disturbance as
    the observer's (true: :data:`ESTIMATOR_GAINS`; a mapping changes some of them). A sensor's
    noise then reaches its answers through a filter whose predictions carry the motion, so that
    its gains do not lag (under ``realistic``, with the lead and the bound: drawn airframes 82 %
    with the window of 5, 88 % with it, 95 % on the true state; docs/notebook/vehicles.md). Off
    by default.

    ``blind`` (with ``estimator``): it knows the airframe as built and realism's ranges, not this
    episode's draws: its model and gains are the nominal vehicle's, its motors lag by the
    airframe's time constant plus the middle of realism's, its delay is sized on realism's largest
    latency, its estimator models the motors' thrust from the thrusts commanded and learns an
    angular acceleration's disturbance (gain ``spin``) as it learns the acceleration's, which its
    attitude loop meets. Its answers are then a function of what a student holds (its history) and
    the airframe (which a student infers nominally): a measure of what the privileged draws are
    worth (under ``realistic``: 38-49 % on the Crazyflie, racer5 and drawn airframes, against
    88-95 % told them; docs/notebook/vehicles.md). Off by default.

    Its settings were picked by hand, flying the presets, the held-out airframes and drawn ones;
    so a student of it has seen the held-out airframes through the teacher's tuning, and is judged
    on that footing."""

    def __init__(self, sim, attitude: float = 0.8, position: float = 0.27, zeta: float = 0.866, integral: float = 0.192,
                 wmax: float = 9.0, tilt_rad: float = 0.5, max_tilt_deg: float = 40.0,
                 heading: str = "current", told_wind: bool = False, observer_s: float = 0.0,
                 max_attitude_error: float | None = None, motor_lead: float = 0.0, true_state: bool = False,
                 sensed_window: int = 1, estimator: bool | dict = False, blind: bool = False) -> None:  # fmt: skip
        if sim.task.name != "hover" or not sim.commanded or not sim.task.options.error_integral:
            raise ConfigError(
                "the airframe-hover teacher flies the hover in action_mode command with error_integral: true"
            )
        self.sim = sim
        self.attitude, self.position, self.zeta, self.integral = attitude, position, zeta, integral
        self.wmax, self.tilt_rad, self.max_tilt_deg = wmax, tilt_rad, max_tilt_deg
        if heading not in ("start", "current"):
            raise ConfigError(f"airframe-hover heading must be 'start' or 'current', got {heading!r}")
        self.hold_start = heading == "start"
        self.told_wind = bool(told_wind)
        if isinstance(observer_s, bool) or not isinstance(observer_s, (int, float)) or observer_s < 0:
            raise ConfigError(f"airframe-hover observer_s must be a time constant >= 0 s, got {observer_s!r}")
        if observer_s and told_wind:
            raise ConfigError("airframe-hover: told_wind or observer_s, not both")
        self.observer_s = float(observer_s)
        bound = max_attitude_error
        if bound is not None and (isinstance(bound, bool) or not isinstance(bound, (int, float)) or not 0 < bound <= 1):
            raise ConfigError(f"airframe-hover max_attitude_error must be in (0, 1], got {max_attitude_error!r}")
        self.max_attitude_error = max_attitude_error
        if isinstance(motor_lead, bool) or not isinstance(motor_lead, (int, float)) or not 0 <= motor_lead < 1:
            raise ConfigError(f"airframe-hover motor_lead must be in [0, 1), got {motor_lead!r}")
        self.motor_lead = float(motor_lead)
        if not isinstance(true_state, bool):
            raise ConfigError(f"airframe-hover true_state must be true or false, got {true_state!r}")
        self.true_state = true_state
        window = sensed_window
        if isinstance(window, bool) or not isinstance(window, int) or not 1 <= window <= 1 + sim.observation_history:
            raise ConfigError(
                f"airframe-hover sensed_window must be a whole number of observations from 1 to 1 + the env's "
                f"observation_history ({1 + sim.observation_history}), got {sensed_window!r}"
            )
        if window > 1 and true_state:
            raise ConfigError("airframe-hover: true_state or sensed_window, not both")
        self.window = window
        if not isinstance(blind, bool):
            raise ConfigError(f"airframe-hover blind must be true or false, got {blind!r}")
        if blind and estimator is False:
            raise ConfigError("airframe-hover: blind models the motors in the estimator; give it with estimator")
        self.blind = blind
        self.estimator = self._estimator(estimator)
        if self.estimator is not None and (observer_s or told_wind or true_state or window > 1):
            raise ConfigError(
                "airframe-hover: the estimator reads the sensed state and estimates the disturbance itself; "
                "give it without observer_s, told_wind, true_state and sensed_window"
            )
        self.tau = np.zeros(sim.n)  # per drone: its motors' time constant (for the lead)
        self.mixed = np.zeros((sim.n, 4))  # the mixer's thrusts of the last step (for the lead)
        self.disturbance = np.zeros((sim.n, 3))  # m/s^2, the observer's estimate per drone
        self._last = None  # the last step's velocity (N, 3), body z (N, 3) and motor thrusts (N, 4)
        self.yaw = np.zeros(sim.n)  # the heading each drone holds: its start's
        self.mass = np.zeros(sim.n)  # per drone, set at each episode's start (see _start)
        self.weight = np.zeros(sim.n)
        self.J = np.zeros((sim.n, 3))
        self.gain = np.ones((sim.n, 4))
        self.w_att = np.zeros(sim.n)
        self.controls = np.zeros((sim.n, N_CONTROL))

    def _start(self, idx: np.ndarray, obs: np.ndarray) -> None:
        """Drones ``idx`` at an episode's start: their heading, airframe and gains."""
        from agilequad.control.base import heading, rotations

        sim = self.sim
        self.yaw[idx] = heading(rotations(obs[idx, 6:10]))
        p = sim._packed_params[idx]
        real = sim._real
        if real is None:
            gain, tau = np.ones((len(idx), 4)), np.full(len(idx), sum(sim.airframe.motor_lag()) / 2.0)
            latency = np.zeros(len(idx))
        elif self.blind:  # the airframe as built and realism's ranges, not this episode's draws
            p, gain = real._nominal[idx], np.ones((len(idx), 4))
            ranges = Realism.coerce(sim.options.realism)
            lag = real._base_lag[idx] if sim.any_vehicle else np.tile(sim.airframe.motor_lag(), (len(idx), 1))
            tau = lag.mean(axis=1) + 0.5 * (np.mean(ranges.motor_tau_up_s) + np.mean(ranges.motor_tau_down_s))
            latency = np.full(len(idx), ranges.latency_s[1])
            self.estimator.start(idx, p, tau)
        else:
            act = real.actuation[idx]
            gain = act[:, A_GAIN0 : A_GAIN0 + 4]
            tau, latency = 0.5 * (act[:, A_TAU_UP] + act[:, A_TAU_DOWN]), act[:, A_LATENCY]
        m, J = p[:, P_MASS], p[:, [P_IXX, P_IYY, P_IZZ]]
        delay = (1.0 - self.motor_lead) * tau + latency + 0.5 * sim.dt + 0.5 * (self.window - 1) * sim.dt
        fmax = sim.max_thrusts[idx] * gain.min(axis=1)
        hover = m * p[:, P_GRAVITY] / 4.0
        alpha = 2.0 * p[:, P_ARM] * np.minimum(hover, fmax - hover) / J[:, 0]
        w_att = np.minimum(
            np.minimum(self.wmax, self.attitude / delay), np.sqrt(np.maximum(alpha, 1e-6) / self.tilt_rad)
        )
        self.mass[idx], self.weight[idx], self.J[idx], self.gain[idx], self.w_att[idx] = m, 4.0 * hover, J, gain, w_att
        self.tau[idx], self.mixed[idx] = tau, hover[:, None]
        c = np.zeros((len(idx), N_CONTROL))
        c[:, [C_IXX, C_IYY, C_IZZ]] = J
        c[:, C_HALF_ARM] = 0.5 * p[:, P_ARM]
        c[:, C_TORQUE_RATIO] = p[:, P_TORQUE_RATIO]
        c[:, C_MAX_THRUST] = fmax
        self.controls[idx] = c

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        from agilequad.control.base import desired_rotation, heading, limit_tilt, read_state
        from agilequad.control.geometric import thrust_and_moment

        sim = self.sim
        start = np.flatnonzero(sim.steps == 0)  # episodes at their start (at reset, or restarted by the last step)
        if self.true_state and sim._real is not None and sim._noisy:
            obs = self._true(obs)
        elif self.window > 1:
            obs = self._windowed(obs)
        elif self.estimator is not None:
            obs = self._estimated(obs, start)
        if start.size:
            self._start(start, obs)
        m, w_att = self.mass, self.w_att
        w_pos = self.position * w_att
        x, v, R, omega = read_state("hover", obs)
        accel = (w_pos**2)[:, None] * obs[:, 13:16] - (2.0 * self.zeta * w_pos)[:, None] * v
        accel += (self.integral * w_pos**3)[:, None] * obs[:, 16:19]
        if self.told_wind and sim._real is not None:
            accel -= sim._real.accel  # the wind and gusts of the last step, met before they push
        if self.observer_s:
            accel -= self._observe_disturbance(start, v, R)
        elif self.estimator is not None:
            accel -= self.estimator.disturbance
        force = m[:, None] * accel
        force[:, 2] = np.minimum(force[:, 2] + self.weight, 4.0 * self.controls[:, C_MAX_THRUST] * 0.92)
        limit_tilt(force, self.max_tilt_deg, 0.2 * self.weight)
        R_d = desired_rotation(force, self.yaw if self.hold_start else heading(R))
        k_R, k_w = (w_att**2)[:, None], (2.0 * self.zeta * w_att)[:, None]
        wrench = thrust_and_moment(force, R, R_d, omega, self.J, k_R, k_w, self.max_attitude_error)
        if self.blind:
            wrench[:, 1:] -= self.J * self.estimator.spin
        thrusts = np.empty((sim.n, 4))
        mix_wrenches(wrench, self.controls, thrusts)
        if self.motor_lead:
            before, self.mixed = self.mixed, thrusts.copy()
            thrusts += (self.motor_lead * self.tau / sim.dt)[:, None] * (thrusts - before)
            thrusts = np.clip(thrusts, 0.0, self.controls[:, C_MAX_THRUST, None])
        return np.clip(curve_command(sim._curves[:, None, :], thrusts / self.gain), 0.0, 1.0)

    def _estimator(self, setting) -> ModelEstimator | None:
        """The ``estimator`` setting (false, true: :data:`ESTIMATOR_GAINS`, or a mapping of some of
        them) as the batch's estimator, or None."""
        if setting is False:
            return None
        if setting is True:
            setting = {}
        if not isinstance(setting, dict):
            raise ConfigError(f"airframe-hover estimator must be true, false or a mapping of gains, got {setting!r}")
        unknown = sorted(set(setting) - set(ESTIMATOR_GAINS))
        if unknown:
            raise ConfigError(
                f"airframe-hover estimator: unknown gain {unknown[0]!r}; choose of {', '.join(ESTIMATOR_GAINS)}"
            )
        gains = {**ESTIMATOR_GAINS, **setting}
        for name, gain in gains.items():
            if isinstance(gain, bool) or not isinstance(gain, (int, float)) or not 0 < gain <= 1:
                raise ConfigError(f"airframe-hover estimator gain {name} must be in (0, 1], got {gain!r}")
        return ModelEstimator(self.sim, gains, self.blind)

    def _estimated(self, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
        """``obs`` with the estimator's state for the sensed one, and setpoint − position [13:16]
        from it."""
        out = np.array(obs[:, :19], dtype=np.float64)
        state = self.estimator(out, start)
        out[:, 13:16] += out[:, 0:3] - state[:, 0:3]
        out[:, 0:13] = state
        return out

    def _true(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` with the true state for the sensed one: the state [0:13] and setpoint − position
        [13:16] (the error integral [16:19] is of the true position already)."""
        true = np.array(obs[:, :19], dtype=np.float64)
        states = self.sim.states
        true[:, 13:16] += obs[:, 0:3] - states[:, 0:3]
        true[:, 0:13] = states
        return true

    def _windowed(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` with the mean of its ``window`` newest observations (the present one and the
        earlier ones the observation holds) for the state and setpoint − position [0:16]; the
        earlier quaternions take the sign of the present one before they are averaged."""
        sim, k, d = self.sim, self.window, self.sim.task.obs_dim
        past = obs[:, sim._past_start : sim._past_start + d * (k - 1)].reshape(len(obs), k - 1, d)
        stack = np.concatenate([obs[:, None, :d], past], axis=1).astype(np.float64)  # (N, K, D) newest first
        flip = np.einsum("nkq,nq->nk", stack[:, :, 6:10], stack[:, 0, 6:10]) < 0.0
        stack[:, :, 6:10] *= np.where(flip, -1.0, 1.0)[:, :, None]
        out = np.array(obs[:, :19], dtype=np.float64)
        out[:, :16] = stack[:, :, :16].mean(axis=1)
        out[:, 6:10] /= np.linalg.norm(out[:, 6:10], axis=1, keepdims=True)
        return out

    def _observe_disturbance(self, start: np.ndarray, v: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The observer's step (see the class): its estimate (N, 3), m/s^2."""
        sim = self.sim
        motors = (sim._real.motors if sim._real is not None else sim.thrusts).copy()
        if self._last is not None:
            v0, z0, f0 = self._last
            mean = 0.5 * (f0 + motors) if sim._real is not None else motors  # ideal: held over the step
            thrust = 0.5 * (z0 + R[:, :, 2]) * (mean.sum(axis=1) / self.mass)[:, None]
            thrust[:, 2] -= self.weight / self.mass  # g
            residual = (v - v0) / sim.dt - thrust
            self.disturbance += sim.dt / (self.observer_s + sim.dt) * (residual - self.disturbance)
        self.disturbance[start] = 0.0
        self._last = (v.copy(), R[:, :, 2].copy(), motors)
        return self.disturbance


class PilotTeacher:
    """A pilot trained with ``airframe_observation`` (``path``: its model zip) flying a student
    env that has the same options but that one: each step the airframe's features of this episode
    are put where the teacher's observation has them, before the dial's entry."""

    def __init__(self, sim, path: str) -> None:
        from agilequad.evaluation.pilot import load_pilot  # the evaluation layer loads model files

        self.pilot = load_pilot(path)
        self.sim = sim
        told = self.pilot.env_kwargs.get("airframe_observation", False)
        if not told or sim.airframe_observation:
            raise ConfigError(
                f"teacher {path}: a pilot trained with airframe_observation teaches a student env without it"
            )
        if self.pilot.obs_dim != sim.obs_dim + N_AIRFRAME_FEATURES or self.pilot.action_mode != sim.action_mode:
            raise ConfigError(
                f"teacher {path}: its observation ({self.pilot.obs_dim}) and action mode ({self.pilot.action_mode}) "
                f"do not fit the student env's ({sim.obs_dim} + {N_AIRFRAME_FEATURES} airframe features, "
                f"{sim.action_mode}); give the student the teacher's env options but airframe_observation"
            )
        self.features = np.zeros((sim.n, N_AIRFRAME_FEATURES))  # each drone's, set at its episode's start

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        sim = self.sim
        start = np.flatnonzero(sim.steps == 0)
        if start.size:
            self.features[start] = sim._airframe_features(start)
        cut = sim._features_start
        return self.pilot(np.concatenate([obs[:, :cut], self.features, obs[:, cut:]], axis=1))


TEACHERS: dict[str, type] = {"ctbr-flip": CtbrFlip, "airframe-hover": AirframeHover, "pilot": PilotTeacher}
"""Teachers by name, as a profile's ``pretrain: {teacher: NAME}`` gives them."""


def make_teacher(name: str, sim, **kwargs) -> Teacher:
    """The teacher ``name`` for the batch ``sim`` (a :class:`~agilequad.envs.core.QuadBatch`)."""
    if name not in TEACHERS:
        raise ConfigError(f"unknown teacher {name!r}; choose one of {', '.join(TEACHERS)}")
    try:
        return TEACHERS[name](sim, **kwargs)
    except TypeError as exc:
        raise ConfigError(f"teacher {name!r}: {exc}") from None


__all__ = [
    "ESTIMATOR_GAINS",
    "TEACHERS",
    "AirframeHover",
    "CtbrFlip",
    "ModelEstimator",
    "PilotTeacher",
    "Teacher",
    "make_teacher",
]
