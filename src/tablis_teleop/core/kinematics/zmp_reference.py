r"""COM and ZMP references of the smoothed posture (thesis control flow, steps 7–8).

After the spline smoother, the COM reference is the centre of mass of the
smoothed posture (``pinocchio.centerOfMass``). Its acceleration is taken by a
two-frame backward difference,

    p̈_k = 2 ((p_k − p_{k−1}) / Δt_k − (p_{k−1} − p_{k−2}) / Δt_{k−1}) / (Δt_k + Δt_{k−1})

(``(p_k − 2p_{k−1} + p_{k−2}) / Δt²`` at a fixed period), low-passed at 5 Hz
with a Butterworth filter ([impl]: 5 Hz for the accelerations used for the
ZMP), and the ZMP reference follows the linear inverted pendulum,

    p_zmp,xy = p_xy − (h / g) p̈_xy,   h = p_z − z_floor,   g = 9.80665 m/s².

The balance assist uses it to decide forced landings (flow step 2 of the next
cycle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy import signal

from tablis_teleop.core.config import require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel

Vec = NDArray[np.float64]

STANDARD_GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class LowPassConfig:
    """Butterworth low-pass settings (cut-off in Hz, filter order)."""

    cutoff_hz: float = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(self.cutoff_hz > 0.0, name, "cutoff_hz", self.cutoff_hz, "must be > 0")
        require(1 <= self.order <= 8, name, "order", self.order, "must be in 1..8")


class ButterworthLowPass:
    """Digital Butterworth low-pass on a vector signal, one sample per :meth:`step`.

    Coefficients come from ``scipy.signal.butter`` (second-order sections) for
    the sampling rate ``1 / dt`` and are recomputed only when ``dt`` changes.
    The sections run in transposed direct form II on numpy vectors, which for
    one sample is much cheaper than calling ``sosfilt``. If the cut-off is at
    or above the Nyquist frequency the signal passes unchanged.
    """

    def __init__(self, config: LowPassConfig | None = None) -> None:
        self.config = config or LowPassConfig()
        self._dt: float | None = None
        self._sos: Vec | None = None
        self._state: Vec | None = None  # (sections, 2, size)
        self._initial: Vec | None = None

    def reset(self, x0: Vec | float | None = None) -> None:
        """Forget the history; the next output starts at steady state ``x0`` (default 0)."""
        self._state = None
        self._initial = None if x0 is None else np.atleast_1d(np.asarray(x0, dtype=float)).copy()

    def _design(self, dt: float) -> None:
        fs = 1.0 / dt
        if self.config.cutoff_hz >= 0.5 * fs:
            self._sos = None
        else:
            self._sos = np.asarray(
                signal.butter(self.config.order, self.config.cutoff_hz, fs=fs, output="sos")
            )
        self._dt = dt

    def step(self, x: Vec | float, dt: float) -> Vec:
        """Filter one sample ``x`` taken ``dt`` seconds after the previous one."""
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if self._dt is None or abs(dt - self._dt) > 1e-12 * max(dt, 1.0):
            self._design(dt)
        sos = self._sos
        if sos is None:
            return x.copy()
        if self._state is None or self._state.shape[2] != x.size:
            start = self._initial if self._initial is not None else np.zeros_like(x)
            zi = signal.sosfilt_zi(sos)  # steady state for a unit step
            self._state = zi[:, :, None] * np.broadcast_to(start, x.shape)[None, None, :]
        y = x
        state = self._state
        for k in range(sos.shape[0]):
            b0, b1, b2, _, a1, a2 = sos[k]
            z = state[k]
            out = b0 * y + z[0]
            z[0] = b1 * y - a1 * out + z[1]
            z[1] = b2 * y - a2 * out
            y = out
        return np.array(y)


@dataclass(frozen=True)
class ZmpReferenceConfig:
    """Settings of the COM/ZMP reference (thesis [impl] defaults)."""

    acceleration_cutoff_hz: float = 5.0
    acceleration_filter_order: int = 2
    gravity_mps2: float = STANDARD_GRAVITY_MPS2

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(self.gravity_mps2 > 0.0, name, "gravity_mps2", self.gravity_mps2, "must be > 0")
        require(
            self.acceleration_cutoff_hz > 0.0,
            name,
            "acceleration_cutoff_hz",
            self.acceleration_cutoff_hz,
            "must be > 0",
        )


@dataclass(frozen=True, eq=False)
class ZmpReference:
    """COM and ZMP references of one cycle (world frame).

    Attributes:
        com_position_m: (3,) COM of the smoothed posture.
        com_velocity_mps: (3,) backward difference of the COM.
        com_acceleration_mps2: (3,) low-passed two-frame backward difference.
        zmp_position_m: (3,) LIPM ZMP; z is the floor height.
        com_height_m: ``h`` used, COM height above the floor.

    """

    com_position_m: Vec
    com_velocity_mps: Vec
    com_acceleration_mps2: Vec
    zmp_position_m: Vec
    com_height_m: float


class ZmpReferenceGenerator:
    """COM → (velocity, filtered acceleration, LIPM ZMP), one sample per step.

    Args:
        robot: the robot, for :meth:`step` (COM from a configuration); may be
            ``None`` when only :meth:`step_com` is used.
        config: settings.

    """

    def __init__(self, robot: RobotModel | None, config: ZmpReferenceConfig | None = None) -> None:
        self.robot = robot
        self.config = config or ZmpReferenceConfig()
        self._data = robot.model.createData() if robot is not None else None
        self._filter = ButterworthLowPass(
            LowPassConfig(self.config.acceleration_cutoff_hz, self.config.acceleration_filter_order)
        )
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next sample gets zero velocity and acceleration."""
        self._previous: Vec | None = None
        self._previous_velocity = np.zeros(3)
        self._previous_dt: float | None = None
        self._filter.reset(np.zeros(3))

    def com_of(self, q: Vec) -> Vec:
        """Centre of mass (m, world) of configuration ``q``."""
        if self.robot is None or self._data is None:
            raise ValueError("ZmpReferenceGenerator was built without a robot")
        return np.array(pin.centerOfMass(self.robot.model, self._data, np.asarray(q, float), False))

    def step(self, q: Vec, dt: float, floor_height_m: float = 0.0) -> ZmpReference:
        """References for the smoothed configuration ``q`` (nq), ``dt`` after the last one."""
        return self.step_com(self.com_of(q), dt, floor_height_m)

    def step_com(self, com_position_m: Vec, dt: float, floor_height_m: float = 0.0) -> ZmpReference:
        """References for a COM position sample.

        Raises:
            InputRejected: non-finite COM or floor height.
            ValueError: ``dt <= 0``.

        """
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        com = np.asarray(com_position_m, dtype=float).reshape(3)
        if not np.isfinite(com).all():
            raise InputRejected("com_position_m", com.tolist(), "non-finite")
        if not np.isfinite(floor_height_m):
            raise InputRejected("floor_height_m", floor_height_m, "non-finite")
        if self._previous is None:
            velocity = np.zeros(3)
            raw_acceleration = np.zeros(3)
        else:
            velocity = (com - self._previous) / dt
            if self._previous_dt is None:
                raw_acceleration = np.zeros(3)  # only one frame of history yet
            else:
                raw_acceleration = (
                    2.0 * (velocity - self._previous_velocity) / (dt + self._previous_dt)
                )
            self._previous_dt = dt
        self._previous = com
        self._previous_velocity = velocity
        acceleration = self._filter.step(raw_acceleration, dt)
        height = float(com[2] - floor_height_m)
        zmp = np.empty(3)
        zmp[:2] = com[:2] - (height / self.config.gravity_mps2) * acceleration[:2]
        zmp[2] = floor_height_m
        return ZmpReference(com.copy(), velocity, acceleration, zmp, height)
