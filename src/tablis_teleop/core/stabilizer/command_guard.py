"""Whole-body command validation, and the safe double-support hold when the command goes stale.

:meth:`CommandGuard.accept` checks a
:class:`~tablis_teleop.core.types.WholeBodyCommand` against the robot and
raises :class:`~tablis_teleop.core.errors.InputRejected` (the caller counts
it and keeps the last valid one): non-finite numbers, arrays whose size
differs from ``joint_names``, unknown or duplicate joint names, a missing IK
joint, joints beyond their limits by more than ``joint_limit_tolerance_rad``,
a non-unit base quaternion, a stamp not newer than the last accepted one.

:meth:`CommandGuard.effective` gives the command the stabilizer works on at
time ``t``:

* **ACTIVE**: the newest valid command, while it is at most
  ``command_timeout_s`` old (sim time in lockstep runs).
* **HOLDING**: older than that (or none yet): the robot moves, at a fraction
  of its joints' average speeds (spline smoother), to a safe double-support
  posture solved by the IK one iteration per cycle: both soles flat at their
  last commanded x, y and yaw (a lifted foot lowered to the height of the
  loaded ones), the COM where the initial posture has it relative to the
  soles' midpoint, at the last commanded height,
  the pelvis upright, the hands where they were.
* **ESTOP** (``effective(..., estop=True)``, the teleoperation mode's
  emergency stop): the same hold, whatever the command's age, counted in
  ``estop_holds`` (not a stale hold); when the stop is released the robot
  resumes like after any hold.
* **RESUMING**: a fresh command after a hold: the output blends from the
  held posture to the live command over ``resume_time_s`` (smoothstep), so
  motion resumes without a jump.

Before the first command the robot holds its initial posture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import FEET, RobotModel
from tablis_teleop.core.kinematics.smoother import SplineSmoother
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    IkTargets,
    WholeBodyIK,
    targets_from_posture,
)
from tablis_teleop.core.stabilizer.types import StabilizerMode
from tablis_teleop.core.types import StageStamp, Vec, WholeBodyCommand

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class CommandGuardConfig:
    """Validation and hold settings."""

    command_timeout_s: float = param(
        0.1, "a command older than this triggers the hold (s)", lo=0.004, hi=10.0
    )
    joint_limit_tolerance_rad: float = param(
        0.02, "accepted excess over the IK joint limits (rad); beyond: rejected", lo=0.0, hi=0.5
    )
    hold_speed_fraction: float = param(
        0.15, "hold motion speed, fraction of V_avg", lo=0.01, hi=1.0
    )
    resume_time_s: float = param(
        1.0, "blend time from the hold posture back to the command (s)", lo=0.0, hi=10.0
    )


@dataclass(frozen=True, eq=False)
class ValidCommand:
    """A validated command in model order: ``q`` (nq), ``v`` (nv) and the references (world, m)."""

    stamp_ns: int
    q: Vec
    v: Vec
    com_ref_m: Vec
    zmp_ref_m: Vec
    trace: tuple[StageStamp, ...] = ()


@dataclass(frozen=True, eq=False)
class EffectiveCommand:
    """What the stabilizer follows this cycle (see module docstring)."""

    q: Vec
    v: Vec
    com_ref_m: Vec
    zmp_ref_m: Vec
    mode: StabilizerMode
    age_s: float
    source: ValidCommand | None


def _smoothstep(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s * s * (3.0 - 2.0 * s)


class CommandGuard:
    """See module docstring. One per stabilizer; ``t`` and ``dt`` are passed in."""

    def __init__(self, robot: RobotModel, config: CommandGuardConfig | None = None) -> None:
        self.robot = robot
        self.config = config or CommandGuardConfig()
        self._model = robot.model
        self._data = self._model.createData()
        self._index = {name: i for i, name in enumerate(robot.joint_names)}
        self._locked = set(robot.locked_joint_values_rad)
        tol = self.config.joint_limit_tolerance_rad
        self._lower = np.asarray(robot.joint_lower_rad) - tol
        self._upper = np.asarray(robot.joint_upper_rad) + tol
        self._ik = WholeBodyIK(robot, IkConfig(iterations_per_cycle=1))
        self._hold_smoother = SplineSmoother(
            np.asarray(robot.v_avg_tangent) * self.config.hold_speed_fraction,
            difference=lambda q, q_ref: np.asarray(pin.difference(self._model, q, q_ref)),
            integrate=lambda q, step: np.asarray(pin.integrate(self._model, q, step)),
        )
        self._names_cache: tuple[tuple[str, ...], np.ndarray] | None = None
        initial = targets_from_posture(robot, robot.q_initial, self._data)
        assert initial.com_position_m is not None
        assert initial.left_foot is not None and initial.right_foot is not None
        mid0 = 0.5 * (initial.left_foot.position_m + initial.right_foot.position_m)
        self._standing_com_offset = tuple((initial.com_position_m - mid0)[:2])
        self.reset()

    def reset(self, q: Vec | None = None) -> None:
        """Forget every command; hold ``q`` (default: the initial posture)."""
        self.latest: ValidCommand | None = None
        q0 = np.array(self.robot.q_initial if q is None else q, dtype=float)
        self._last_output = q0
        self._mode = StabilizerMode.HOLDING
        self._resume_from: tuple[Vec, Vec, Vec] | None = None
        self._resume_elapsed_s = 0.0
        self.stale_holds = 0
        self.estop_holds = 0
        self._start_hold(q0, (True, True))

    # ------------------------------------------------------------------ validation

    def _order(self, names: tuple[str, ...]) -> np.ndarray:
        """Index into ``names`` of each IK joint; raises on unknown/duplicate/missing names."""
        if self._names_cache is not None and self._names_cache[0] == names:
            return self._names_cache[1]
        unknown = [n for n in names if n not in self._index and n not in self._locked]
        if unknown:
            raise InputRejected("joint_names", unknown[:5], "unknown joints")
        if len(set(names)) != len(names):
            raise InputRejected("joint_names", list(names)[:5], "duplicate joint names")
        position = {n: i for i, n in enumerate(names)}
        missing = [n for n in self.robot.joint_names if n not in position]
        if missing:
            raise InputRejected("joint_names", missing[:5], "IK joints missing from the command")
        order = np.array([position[n] for n in self.robot.joint_names], dtype=np.int64)
        self._names_cache = (names, order)
        return order

    def validate(self, command: WholeBodyCommand) -> ValidCommand:
        """Check ``command`` (see module docstring) and return it in model order."""
        names = tuple(command.joint_names)
        positions = np.asarray(command.positions_rad, dtype=float).reshape(-1)
        velocities = np.asarray(command.velocities_radps, dtype=float).reshape(-1)
        if positions.shape != (len(names),):
            raise InputRejected("positions_rad", positions.shape, f"expected {len(names)} values")
        if velocities.size and velocities.shape != (len(names),):
            raise InputRejected(
                "velocities_radps", velocities.shape, f"expected {len(names)} values (or none)"
            )
        order = self._order(names)
        if not np.all(np.isfinite(positions)):
            raise InputRejected("positions_rad", positions.tolist()[:8], "non-finite")
        if velocities.size and not np.all(np.isfinite(velocities)):
            raise InputRejected("velocities_radps", velocities.tolist()[:8], "non-finite")
        joints = positions[order]
        outside = (joints < self._lower) | (joints > self._upper)
        if np.any(outside):
            i = int(np.flatnonzero(outside)[0])
            raise InputRejected(
                f"positions_rad[{self.robot.joint_names[i]}]",
                float(joints[i]),
                f"outside [{self._lower[i]:.4f}, {self._upper[i]:.4f}] (limits + tolerance)",
            )
        base = command.base_pose.validated("base_pose")
        for field in ("com_ref_m", "zmp_ref_m"):
            value = np.asarray(getattr(command, field), dtype=float).reshape(-1)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise InputRejected(field, value.tolist(), "expected 3 finite values")
        q = np.concatenate(
            [
                base.position_m,
                base.quaternion_xyzw / np.linalg.norm(base.quaternion_xyzw),
                np.clip(joints, self.robot.joint_lower_rad, self.robot.joint_upper_rad),
            ]
        )
        v = np.zeros(self.robot.nv)
        if velocities.size:
            v[6:] = velocities[order]
        return ValidCommand(
            int(command.stamp_ns),
            q,
            v,
            np.asarray(command.com_ref_m, float),
            np.asarray(command.zmp_ref_m, float),
            tuple(command.trace),
        )

    def accept(self, command: WholeBodyCommand) -> ValidCommand:
        """Validate and store ``command`` as the newest one (InputRejected: state unchanged)."""
        valid = self.validate(command)
        if self.latest is not None and valid.stamp_ns <= self.latest.stamp_ns:
            raise InputRejected(
                "header.stamp",
                valid.stamp_ns,
                f"not newer than the last accepted {self.latest.stamp_ns}",
            )
        self.latest = valid
        return valid

    # ------------------------------------------------------------------ effective command

    def _com(self, q: Vec) -> Vec:
        return np.array(pin.centerOfMass(self._model, self._data, q, False))

    def _start_hold(self, q_from: Vec, contacts: tuple[bool, bool]) -> None:
        """Targets of the safe posture, from the posture ``q_from`` being left."""
        posture = targets_from_posture(self.robot, q_from, self._data)
        feet = {key: posture.frame(key) for key in FEET}
        loaded = [feet[k].position_m[2] for k, c in zip(FEET, contacts, strict=True) if c]
        floor_z = min(loaded) if loaded else min(f.position_m[2] for f in feet.values())
        flat: dict[str, FrameTarget] = {}
        yaws = []
        for key, foot in feet.items():
            yaw = math.atan2(foot.rotation[1, 0], foot.rotation[0, 0])
            yaws.append(yaw)
            position = foot.position_m.copy()
            if position[2] > floor_z:
                position[2] = floor_z
            flat[key] = FrameTarget(position, pin.utils.rpyToMatrix(0.0, 0.0, yaw))
        mid = 0.5 * (flat["left_foot"].position_m + flat["right_foot"].position_m)
        assert posture.com_position_m is not None
        heading = math.atan2(sum(math.sin(y) for y in yaws), sum(math.cos(y) for y in yaws))
        # The robot's own standing COM offset from the soles' midpoint, turned with the feet.
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = self._standing_com_offset
        com = np.array(
            [mid[0] + c * dx - s * dy, mid[1] + s * dx + c * dy, posture.com_position_m[2]]
        )
        self._hold_targets = IkTargets(
            com_position_m=com,
            left_foot=flat["left_foot"],
            right_foot=flat["right_foot"],
            left_hand=posture.left_hand,
            right_hand=posture.right_hand,
            head=None,
            base=FrameTarget(None, pin.utils.rpyToMatrix(0.0, 0.0, heading)),
        )
        self._hold_ik_q = np.array(q_from, dtype=float)
        self._hold_smoother.reset(q_from)
        self._hold_floor_z = floor_z

    def _hold_step(self, dt: float) -> tuple[Vec, Vec, Vec]:
        self._hold_ik_q = self._ik.solve(self._hold_ik_q, self._hold_targets).q
        state = self._hold_smoother.step(self._hold_ik_q, dt)
        com = self._com(state.q)
        return state.q, com, np.array([com[0], com[1], self._hold_floor_z])

    def effective(
        self,
        t_ns: int,
        dt: float,
        contacts: tuple[bool, bool] = (True, True),
        estop: bool = False,
    ) -> EffectiveCommand:
        """The command to follow at ``t_ns`` (see module docstring).

        Args:
            t_ns: time of the sensor sample this cycle works on (same clock as the stamps).
            dt: control period (s).
            contacts: measured (left, right) foot contact, to lower only lifted feet.
            estop: the emergency stop is on: hold, whatever the command.

        """
        cmd = self.latest
        age_s = math.inf if cmd is None else (t_ns - cmd.stamp_ns) / NS_PER_S
        fresh = cmd is not None and age_s <= self.config.command_timeout_s and not estop
        if not fresh:
            if self._mode != StabilizerMode.HOLDING:
                if estop:
                    self.estop_holds += 1
                else:
                    self.stale_holds += 1
                self._start_hold(self._last_output, contacts)
                self._mode = StabilizerMode.HOLDING
            q, com, zmp = self._hold_step(dt)
            self._last_output = q
            return EffectiveCommand(q, np.zeros(self.robot.nv), com, zmp, self._mode, age_s, None)
        assert cmd is not None
        if self._mode == StabilizerMode.HOLDING:
            if self.config.resume_time_s <= 0.0:
                self._mode = StabilizerMode.ACTIVE
            else:
                q_hold = self._last_output
                com = self._com(q_hold)
                self._resume_from = (q_hold, com, np.array([com[0], com[1], self._hold_floor_z]))
                self._resume_elapsed_s = 0.0
                self._mode = StabilizerMode.RESUMING
        if self._mode == StabilizerMode.RESUMING:
            assert self._resume_from is not None
            self._resume_elapsed_s += dt
            s = _smoothstep(self._resume_elapsed_s / self.config.resume_time_s)
            q_from, com_from, zmp_from = self._resume_from
            q = np.asarray(
                pin.integrate(self._model, q_from, s * pin.difference(self._model, q_from, cmd.q))
            )
            com = (1.0 - s) * com_from + s * cmd.com_ref_m
            zmp = (1.0 - s) * zmp_from + s * cmd.zmp_ref_m
            if s >= 1.0:
                self._mode = StabilizerMode.ACTIVE
            self._last_output = q
            return EffectiveCommand(q, s * cmd.v, com, zmp, StabilizerMode.RESUMING, age_s, cmd)
        self._last_output = cmd.q
        return EffectiveCommand(
            cmd.q, cmd.v, cmd.com_ref_m, cmd.zmp_ref_m, StabilizerMode.ACTIVE, age_s, cmd
        )

    @property
    def mode(self) -> StabilizerMode:
        """Mode of the last :meth:`effective` call."""
        return self._mode
