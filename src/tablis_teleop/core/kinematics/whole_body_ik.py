r"""Whole-body inverse kinematics with a floating base (thesis 3.4.1, Eq 3.12–3.15).

Unknowns are the tangent vector of the floating-base configuration,
``Δq = (v_BASE Δt, ω_BASE Δt, θ_JOINTS Δt)`` (Pinocchio's free-flyer
convention: base twist in the base frame, then joint angles). Constraints
are stacked as in thesis Fig 3.5 with unused rows deleted (Fig 3.6):

=============  =====================================  ===========================
block          error ``Δp``                            Jacobian rows
=============  =====================================  ===========================
feet, hands    ``p_ref − p`` (world axes, m)           ``R · J_local[:3]``
               ``log3(Rᵀ R_ref)`` (frame axes, rad)    ``J_local[3:]``
head           rotation rows only (default ry, rz)     as above
base           rotation rows only                      as above (= ``[0 I 0]``)
COM            ``c_ref − c`` (world, m)                ``∂c/∂q`` (jacobianCenterOfMass)
joint refs     ``θ_ref − θ`` (rad)                     selection of identity rows
=============  =====================================  ===========================

Each iteration is the Levenberg–Marquardt step of Sugihara (2011)::

    Δq = H⁻¹ g,   g = Jᵀ W_p Δp,   H = Jᵀ W_p J + W_n,
    W_n = (Δpᵀ W_p Δp + w̄_n) W_q,   w̄_n = 1e-6

The damping grows with the remaining weighted error, so steps toward an
unreachable target or through a singular (stretched) limb stay finite, and
vanishes near a solution, so reachable targets converge fast (Gauss–Newton-like).
Rotation errors are angle-axis vectors (``pin.log3``) about the frame's own
axes, so "head pitch and yaw" means about the head's y and z axes whatever
the robot's heading.

Joint limits (thesis 3.4.1, item 4: both options): ``W_q`` of a joint that
the gradient pushes toward a limit is multiplied by ``1 + |∂H/∂θ|`` with the
Chan–Dubey (1995) limit function ``H(θ) = (θ_max − θ_min)² / (4 (θ_max − θ)(θ − θ_min))``;
joints that would still leave their range are fixed at the limit and the
step is re-solved for the others; the result is clipped, so joints never
leave the limits. Each step is scaled down uniformly if any joint would move
more than ``max_joint_step_rad`` or the base more than ``max_base_step_m``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.linalg import lapack

from tablis_teleop.core.config import require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import (
    COM_ROWS,
    FRAME_KEYS,
    FRAME_ROWS,
    RobotModel,
)
from tablis_teleop.core.types import QUATERNION_NORM_TOLERANCE, WholeBodyTargets

Vec = NDArray[np.float64]

#: Tolerance of ``‖RᵀR − I‖_max`` and ``|det R − 1|`` for rotation-matrix targets.
ROTATION_MATRIX_TOLERANCE = 1e-6
#: Cap of the Chan–Dubey joint-limit weight multiplier (it is infinite at the limit).
LIMIT_WEIGHT_CAP = 1e8


# --------------------------------------------------------------------------- targets


def rotation_from_quaternion_xyzw(quaternion_xyzw: Vec) -> Vec:
    """Return the 3×3 rotation matrix of a unit quaternion given as (x, y, z, w)."""
    quat = pin.Quaternion(np.asarray(quaternion_xyzw, dtype=float))
    quat.normalize()
    return np.asarray(quat.toRotationMatrix())


def quaternion_xyzw_from_rotation(rotation: Vec) -> Vec:
    """Return the unit quaternion (x, y, z, w) of a 3×3 rotation matrix."""
    return np.asarray(pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs(), dtype=float)


def _orientation(field: str, orientation: object) -> Vec:
    """Turn a (3, 3) rotation matrix or a (4,) quaternion xyzw into a rotation matrix."""
    array = np.asarray(orientation, dtype=float)
    if array.shape == (4,):
        if not np.all(np.isfinite(array)):
            raise InputRejected(field, array.tolist(), "non-finite")
        norm = float(np.linalg.norm(array))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise InputRejected(field, array.tolist(), f"quaternion norm {norm:.6f} is not 1")
        return rotation_from_quaternion_xyzw(array)
    if array.shape == (3, 3):
        return array.copy()
    raise InputRejected(
        field, array.tolist(), "expected a (3, 3) rotation or a (4,) quaternion xyzw"
    )


@dataclass(frozen=True, eq=False)
class FrameTarget:
    """Target pose of one frame in the world frame.

    Attributes:
        position_m: (3,) origin position, or ``None`` for a rotation-only target
            (head, base); rows that need it then reject the target.
        rotation: (3, 3) rotation matrix frame → world.

    """

    position_m: Vec | None
    rotation: Vec

    @staticmethod
    def of(position_m: object | None, orientation: object, field: str = "target") -> FrameTarget:
        """Build from array-likes; ``orientation`` is a (3, 3) matrix or a (4,) quaternion xyzw.

        Raises:
            InputRejected: non-finite values, a non-unit quaternion or wrong shapes.

        """
        position = None
        if position_m is not None:
            position = np.asarray(position_m, dtype=float).reshape(-1)
            if position.shape != (3,):
                raise InputRejected(f"{field}.position", position.tolist(), "expected 3 values")
        return FrameTarget(position, _orientation(f"{field}.orientation", orientation))

    def validate(self, field: str) -> None:
        """Raise :class:`InputRejected` naming ``field`` unless the pose is usable."""
        if self.position_m is not None:
            p = self.position_m
            if np.shape(p) != (3,) or not np.all(np.isfinite(p)):
                raise InputRejected(
                    f"{field}.position", np.asarray(p).tolist(), "non-finite or not (3,)"
                )
        validate_rotation(f"{field}.orientation", self.rotation)


def validate_rotation(field: str, rotation: Vec) -> None:
    """Raise :class:`InputRejected` unless ``rotation`` is a finite proper rotation matrix."""
    r = np.asarray(rotation)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise InputRejected(field, r.tolist(), "non-finite or not (3, 3)")
    orthonormality = float(np.max(np.abs(r.T @ r - np.eye(3))))
    if orthonormality > ROTATION_MATRIX_TOLERANCE or np.linalg.det(r) < 0.0:
        raise InputRejected(field, r.tolist(), f"not a rotation (|RᵀR − I| = {orthonormality:.2e})")


@dataclass(frozen=True, eq=False)
class IkTargets:
    """Whole-body IK targets in the world frame; ``None`` switches a constraint off.

    Attributes:
        com_position_m: (3,) centre-of-mass target.
        left_foot, right_foot, left_hand, right_hand: 6-DOF frame targets.
        head: head orientation target (position unused by the default rows).
        base: base (pelvis) orientation target (position unused by the default rows).
        joint_reference_rad: overrides the YAML joint references (one per
            ``robot.joint_reference_indices``), or ``None`` for the YAML values.

    """

    com_position_m: Vec | None
    left_foot: FrameTarget | None
    right_foot: FrameTarget | None
    left_hand: FrameTarget | None
    right_hand: FrameTarget | None
    head: FrameTarget | None = None
    base: FrameTarget | None = None
    joint_reference_rad: Vec | None = None

    @staticmethod
    def of(
        com_position_m: object | None,
        left_foot: tuple[object, object] | None,
        right_foot: tuple[object, object] | None,
        left_hand: tuple[object, object] | None,
        right_hand: tuple[object, object] | None,
        head_rotation: object | None = None,
        base_rotation: object | None = None,
        joint_reference_rad: object | None = None,
    ) -> IkTargets:
        """Build from array-likes: poses as ``(position_m, rotation or quaternion xyzw)``.

        Raises:
            InputRejected: on wrong shapes, non-finite values, non-unit quaternions.

        """

        def pose(name: str, value: tuple[object, object] | None) -> FrameTarget | None:
            return None if value is None else FrameTarget.of(value[0], value[1], name)

        def rotation(name: str, value: object | None) -> FrameTarget | None:
            return None if value is None else FrameTarget.of(None, value, name)

        com = (
            None if com_position_m is None else np.asarray(com_position_m, dtype=float).reshape(-1)
        )
        ref = None
        if joint_reference_rad is not None:
            ref = np.asarray(joint_reference_rad, dtype=float).reshape(-1)
        return IkTargets(
            com_position_m=com,
            left_foot=pose("left_foot", left_foot),
            right_foot=pose("right_foot", right_foot),
            left_hand=pose("left_hand", left_hand),
            right_hand=pose("right_hand", right_hand),
            head=rotation("head", head_rotation),
            base=rotation("base", base_rotation),
            joint_reference_rad=ref,
        )

    def frame(self, key: str) -> FrameTarget | None:
        """Target of frame ``key`` (one of ``FRAME_KEYS``)."""
        value: FrameTarget | None = getattr(self, key)
        return value

    def validate(self, n_joint_reference: int | None = None) -> None:
        """Raise :class:`InputRejected` on the first unusable field.

        All fields are checked in one batch (this runs every control cycle);
        only when that fails are they checked one by one to name the culprit.

        Args:
            n_joint_reference: expected length of ``joint_reference_rad``, if known.

        """
        try:
            positions = [self.com_position_m] if self.com_position_m is not None else []
            rotations = []
            for key in FRAME_KEYS:
                target = self.frame(key)
                if target is not None:
                    if target.position_m is not None:
                        positions.append(target.position_m)
                    rotations.append(target.rotation)
            p = np.asarray(positions, dtype=float) if positions else np.zeros((0, 3))
            r = np.asarray(rotations, dtype=float) if rotations else np.zeros((0, 3, 3))
            # Stacked, each field must have exactly its own shape (a reshape of the
            # batch would let a (3, 1) position or a flat rotation through).
            ok = p.shape == (len(p), 3) and r.shape == (len(r), 3, 3)
            ok = ok and bool(np.isfinite(p).all() and np.isfinite(r).all())
            if ok and len(r):
                gram = np.matmul(r.transpose(0, 2, 1), r) - np.eye(3)
                # Orthonormal leaves det R = ±1; −1 is a reflection.
                ok = float(np.abs(gram).max()) <= ROTATION_MATRIX_TOLERANCE
                ok = ok and bool((np.linalg.det(r) > 0.0).all())
        except (ValueError, TypeError):
            ok = False  # a wrong shape; found and named below
        if not ok:
            self._validate_one_by_one()
        if self.joint_reference_rad is not None:
            ref = np.asarray(self.joint_reference_rad)
            if not np.all(np.isfinite(ref)):
                raise InputRejected("joint_reference_rad", ref.tolist(), "non-finite")
            if n_joint_reference is not None and ref.shape != (n_joint_reference,):
                raise InputRejected(
                    "joint_reference_rad", ref.tolist(), f"expected {n_joint_reference} values"
                )

    def _validate_one_by_one(self) -> None:
        if self.com_position_m is not None:
            c = np.asarray(self.com_position_m)
            if c.shape != (3,) or not np.all(np.isfinite(c)):
                raise InputRejected("com_position_m", c.tolist(), "non-finite or not (3,)")
        for key in FRAME_KEYS:
            target = self.frame(key)
            if target is not None:
                target.validate(key)


def ik_targets_from_whole_body_targets(targets: WholeBodyTargets) -> IkTargets:
    """Map the message-mirroring :class:`~tablis_teleop.core.types.WholeBodyTargets` to IK targets.

    The COM pose's orientation (the operator's waist tracker) is the base
    rotation target; the head pose's orientation is the head target.

    Raises:
        InputRejected: non-finite values or non-unit quaternions.

    """
    t = targets
    return IkTargets.of(
        com_position_m=t.com.position_m,
        left_foot=(t.left_foot.position_m, t.left_foot.quaternion_xyzw),
        right_foot=(t.right_foot.position_m, t.right_foot.quaternion_xyzw),
        left_hand=(t.left_hand.position_m, t.left_hand.quaternion_xyzw),
        right_hand=(t.right_hand.position_m, t.right_hand.quaternion_xyzw),
        head_rotation=t.head.quaternion_xyzw,
        base_rotation=t.com.quaternion_xyzw,
    )


# --------------------------------------------------------------------------- solver


@dataclass(frozen=True)
class IkConfig:
    """Solver settings (defaults: one LM iteration per control cycle, thesis 3.4.1).

    Attributes:
        iterations_per_cycle: iterations of one :meth:`WholeBodyIK.solve` call by default.
        damping_bias: ``w̄_n`` of Eq 3.15 (thesis: 1e-6).
        max_joint_step_rad: cap of ``|Δθ_i|`` (and base rotation) per iteration.
        max_base_step_m: cap of the base translation per iteration.
        joint_limit_weighting: scale ``W_q`` near limits (Chan–Dubey).
        resolve_at_limits: re-solve with joints that would leave their range fixed.
        stop_when_converged: skip the remaining iterations once converged. Off by
            default: the weak joint-reference rows keep acting in the null
            space after the tasks have converged.
        position_tolerance_m: convergence threshold of every translation residual.
        rotation_tolerance_rad: convergence threshold of every rotation residual.

    """

    iterations_per_cycle: int = 1
    damping_bias: float = 1e-6
    max_joint_step_rad: float = 0.2
    max_base_step_m: float = 0.05
    joint_limit_weighting: bool = True
    resolve_at_limits: bool = True
    stop_when_converged: bool = False
    position_tolerance_m: float = 2e-4
    rotation_tolerance_rad: float = math.radians(0.1)

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(
            self.iterations_per_cycle >= 1,
            name,
            "iterations_per_cycle",
            self.iterations_per_cycle,
            ">= 1",
        )
        require(self.damping_bias > 0.0, name, "damping_bias", self.damping_bias, "must be > 0")
        for key in (
            "max_joint_step_rad",
            "max_base_step_m",
            "position_tolerance_m",
            "rotation_tolerance_rad",
        ):
            require(getattr(self, key) > 0.0, name, key, getattr(self, key), "must be > 0")


@dataclass(frozen=True)
class ConstraintResidual:
    """Remaining error of one constraint over its selected rows (Euclidean norms)."""

    position_m: float = 0.0
    rotation_rad: float = 0.0


@dataclass(frozen=True, eq=False)
class IkResult:
    """Output of :meth:`WholeBodyIK.solve`.

    Attributes:
        q: new configuration (nq), joints within limits.
        residuals: per constraint (``FRAME_KEYS``, ``"com"``, ``"joint_reference"``),
            evaluated at ``q``; inactive constraints are omitted.
        iterations: LM steps taken.
        converged: every active constraint is within tolerance (joint references excluded).
        weighted_error: ``Δpᵀ W_p Δp`` at ``q``.
        step_norm: ``‖Δq‖`` of the last step (tangent space, mixed m / rad).
        joints_at_limit: joints fixed at a limit in the last step.

    """

    q: Vec
    residuals: Mapping[str, ConstraintResidual]
    iterations: int
    converged: bool
    weighted_error: float
    step_norm: float
    joints_at_limit: int


@dataclass(frozen=True)
class _FrameBlock:
    """Rows of one frame constraint: translation rows then rotation rows."""

    key: str
    frame_id: int
    trans_sel: NDArray[np.int64] | slice  # indices into (x, y, z); a slice when all three
    rot_sel: NDArray[np.int64] | slice  # indices into (rx, ry, rz); a slice when all three
    trans_rows: slice
    rot_rows: slice

    @property
    def has_trans(self) -> bool:
        return self.trans_rows.stop > self.trans_rows.start

    @property
    def has_rot(self) -> bool:
        return self.rot_rows.stop > self.rot_rows.start


def _selection(indices: NDArray[np.int64]) -> NDArray[np.int64] | slice:
    """A slice for the full (0, 1, 2) selection (faster than fancy indexing)."""
    return slice(0, 3) if indices.tolist() == [0, 1, 2] else indices


class WholeBodyIK:
    """Robot-agnostic whole-body LM IK; the constraint layout comes from the robot YAML.

    Rows are laid out once at construction (Fig 3.6: unused rows deleted;
    constraints with all-zero weights dropped); a ``None`` target at run time
    zeroes its rows' weights instead, so the layout never changes. Holds one
    ``pinocchio.Data`` as scratch: one instance per thread.
    """

    def __init__(self, robot: RobotModel, config: IkConfig | None = None) -> None:
        self.robot = robot
        self.config = config or IkConfig()
        self.model = robot.model
        self.data = self.model.createData()
        nv = self.model.nv
        constraints = robot.config.constraints
        pos_tol, rot_tol = self.config.position_tolerance_m, self.config.rotation_tolerance_rad

        blocks: list[_FrameBlock] = []
        weights: list[Vec] = []
        segments: list[tuple[str, bool, int]] = []  # (constraint, is_rotation, first row)
        row = 0
        for key in FRAME_KEYS:
            rows_cfg = getattr(constraints, key)
            w_all = rows_cfg.weight_vector()
            idx = np.array(rows_cfg.row_indices(), dtype=np.int64)
            order = np.argsort(idx)  # translation rows first, then rotation rows
            idx, w_all = idx[order], w_all[order]
            if len(idx) == 0 or not np.any(w_all > 0.0):
                continue
            trans, rot = idx[idx < 3], idx[idx >= 3] - 3
            block = _FrameBlock(
                key,
                robot.frame_ids[key],
                _selection(trans),
                _selection(rot),
                slice(row, row + len(trans)),
                slice(row + len(trans), row + len(idx)),
            )
            blocks.append(block)
            if block.has_trans:
                segments.append((key, False, block.trans_rows.start))
            if block.has_rot:
                segments.append((key, True, block.rot_rows.start))
            weights.append(w_all)
            row += len(idx)
        self._blocks = tuple(blocks)

        com_cfg = constraints.com
        com_order = np.argsort([COM_ROWS.index(r) for r in com_cfg.rows])
        com_idx = np.array([COM_ROWS.index(r) for r in com_cfg.rows], dtype=np.int64)[com_order]
        com_w = com_cfg.weight_vector()[com_order]
        if not np.any(com_w > 0.0):
            com_idx, com_w = np.zeros(0, dtype=np.int64), np.zeros(0)
        self._com_sel: NDArray[np.int64] | slice = _selection(com_idx) if len(com_idx) else com_idx
        self._has_com = len(com_idx) > 0
        self._com_rows = slice(row, row + len(com_idx))
        if self._has_com:
            segments.append(("com", False, row))
        weights.append(com_w)
        row += len(com_idx)
        self._task_rows = row  # rows before the joint references

        ref_cfg = constraints.joint_reference
        n_ref = len(robot.joint_reference_indices) if ref_cfg.weight > 0.0 else 0
        self._ref_rows = slice(row, row + n_ref)
        self._ref_v = 6 + np.asarray(robot.joint_reference_indices[:n_ref], dtype=np.int64)
        weights.append(np.full(n_ref, ref_cfg.weight))
        row += n_ref
        self.n_rows = row
        #: Constraint names in row order (for IkResult.residuals).
        self.constraint_names = tuple(dict.fromkeys(name for name, _, _ in segments)) + (
            ("joint_reference",) if n_ref else ()
        )

        self._segments = tuple(segments)
        self._seg_starts = np.array([start for _, _, start in segments], dtype=np.int64)
        self._seg_tol = np.array([rot_tol if is_rot else pos_tol for _, is_rot, _ in segments])
        self._seg_active = np.ones(len(segments), dtype=bool)
        self._w_static = np.concatenate(weights)
        self._w = self._w_static.copy()
        self._jac = np.zeros((row, nv))
        self._err = np.zeros(row)
        # Joint-reference rows are constant selection rows: written once here.
        self._jac[np.arange(self._ref_rows.start, self._ref_rows.stop), self._ref_v] = 1.0
        self._lower = np.asarray(robot.joint_lower_rad, dtype=float)
        self._upper = np.asarray(robot.joint_upper_rad, dtype=float)
        self._range_sq = (self._upper - self._lower) ** 2
        self._w_q = np.asarray(robot.w_q, dtype=float)
        self._diag = np.arange(nv)
        self._frame_targets: list[FrameTarget | None] = [None] * len(blocks)

    # ----------------------------------------------------------------- public

    def solve(self, q: Vec, targets: IkTargets, iterations: int | None = None) -> IkResult:
        """Run up to ``iterations`` LM steps from ``q`` toward ``targets``.

        Args:
            q: current configuration (nq), e.g. the previous cycle's IK output.
            targets: world-frame targets; ``None`` fields switch a constraint off.
            iterations: maximum LM steps (default ``config.iterations_per_cycle``).

        Returns:
            :class:`IkResult` with the new configuration and residuals at it.

        Raises:
            InputRejected: non-finite ``q``, unusable targets, or a target
                missing the position that a selected row needs.

        """
        q = np.array(q, dtype=float)
        if q.shape != (self.model.nq,) or not np.isfinite(q).all():
            raise InputRejected("q", q.tolist()[:8], f"expected {self.model.nq} finite values")
        targets.validate(len(self._ref_v))
        self._set_targets(targets)
        max_iter = self.config.iterations_per_cycle if iterations is None else int(iterations)
        if max_iter < 0:
            raise ValueError(f"iterations must be >= 0, got {max_iter}")
        np.clip(q[7:], self._lower, self._upper, out=q[7:])
        # Repeated integration would let the base quaternion drift off unit length.
        q[3:7] /= np.linalg.norm(q[3:7])

        done = 0
        step_norm = 0.0
        at_limit = 0
        evaluated = False
        for _ in range(max_iter):
            self._evaluate(q, targets, jacobians=True)
            if self.config.stop_when_converged and self._converged():
                evaluated = True
                break
            dq, at_limit = self._step(q)
            q = pin.integrate(self.model, q, dq)
            np.clip(q[7:], self._lower, self._upper, out=q[7:])
            step_norm = float(np.sqrt(dq @ dq))
            done += 1
        if not evaluated:
            self._evaluate(q, targets, jacobians=False)
        return IkResult(
            q=q,
            residuals=self._residuals(targets),
            iterations=done,
            converged=self._converged(),
            weighted_error=float(self._err @ (self._w * self._err)),
            step_norm=step_norm,
            joints_at_limit=at_limit,
        )

    def error_and_jacobian(self, q: Vec, targets: IkTargets) -> tuple[Vec, Vec, Vec]:
        """Return copies of ``Δp``, the diagonal of ``W_p`` and ``J`` at ``q`` (Fig 3.5 rows).

        For tests and diagnostics; :meth:`solve` does not need it. ``J`` maps a
        tangent displacement to the change of the constrained quantities, so
        ``Δp(q ⊕ δ) ≈ Δp(q) − J δ`` where the errors are small.
        """
        q = np.asarray(q, dtype=float)
        targets.validate(len(self._ref_v))
        self._set_targets(targets)
        self._evaluate(q, targets, jacobians=True)
        return self._err.copy(), self._w.copy(), self._jac.copy()

    def targets_at(self, q: Vec) -> IkTargets:
        """Targets that configuration ``q`` satisfies exactly (forward kinematics)."""
        return targets_from_posture(self.robot, q, self.data)

    # ----------------------------------------------------------------- internals

    def _set_targets(self, targets: IkTargets) -> None:
        """Zero the weights of constraints without a target (their rows stay in place)."""
        np.copyto(self._w, self._w_static)
        for i, block in enumerate(self._blocks):
            target = targets.frame(block.key)
            self._frame_targets[i] = target
            if target is None:
                self._w[block.trans_rows] = 0.0
                self._w[block.rot_rows] = 0.0
            elif target.position_m is None and block.has_trans:
                raise InputRejected(
                    f"{block.key}.position", None, "the robot YAML selects translation rows"
                )
        if targets.com_position_m is None:
            self._w[self._com_rows] = 0.0
        if len(self._seg_starts):
            self._seg_active = np.add.reduceat(self._w[: self._task_rows], self._seg_starts) > 0.0

    def _evaluate(self, q: Vec, targets: IkTargets, jacobians: bool) -> None:
        """Fill the error vector (and the Jacobian if ``jacobians``) at ``q``."""
        model, data, jac, err = self.model, self.data, self._jac, self._err
        if jacobians:
            # Also runs the forward kinematics (oMi) on the way.
            pin.computeJointJacobians(model, data, q)
        else:
            pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for block, target in zip(self._blocks, self._frame_targets, strict=True):
            if target is None:
                err[block.trans_rows] = 0.0
                err[block.rot_rows] = 0.0
                continue
            placement = data.oMf[block.frame_id]
            rotation = placement.rotation
            if jacobians:
                j_local = pin.getFrameJacobian(model, data, block.frame_id, pin.LOCAL)
            if block.has_trans:
                err[block.trans_rows] = (target.position_m - placement.translation)[block.trans_sel]
                if jacobians:
                    # Linear velocity of the frame origin in world axes.
                    jac[block.trans_rows] = (rotation @ j_local[:3])[block.trans_sel]
            if block.has_rot:
                err[block.rot_rows] = pin.log3(rotation.T @ target.rotation)[block.rot_sel]
                if jacobians:
                    jac[block.rot_rows] = j_local[3:][block.rot_sel]
        if self._has_com:
            if targets.com_position_m is None:
                err[self._com_rows] = 0.0
            else:
                if jacobians:
                    # Reuses the joint Jacobians above; also sets data.com[0].
                    jac[self._com_rows] = pin.jacobianCenterOfMass(model, data, False)[
                        self._com_sel
                    ]
                    com = data.com[0]
                else:
                    # From the placements of the forward kinematics above.
                    com = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)
                err[self._com_rows] = (targets.com_position_m - com)[self._com_sel]
        if len(self._ref_v):
            ref = targets.joint_reference_rad
            if ref is None:
                ref = self.robot.joint_reference_rad
            err[self._ref_rows] = ref - q[self._ref_v + 1]

    def _step(self, q: Vec) -> tuple[Vec, int]:
        """One LM step (Eq 3.12–3.15) at the state filled by :meth:`_evaluate`."""
        jac, err, w, cfg = self._jac, self._err, self._w, self.config
        jw = jac.T * w  # Jᵀ W_p, W_p diagonal
        gradient = jw @ err  # g, Eq 3.13
        hessian = jw @ jac  # Jᵀ W_p J, Eq 3.14
        damping = (float(err @ (w * err)) + cfg.damping_bias) * self._w_q  # W_n, Eq 3.15
        theta = q[7:]
        if cfg.joint_limit_weighting:
            damping[6:] *= self._limit_multiplier(theta, gradient[6:])
        hessian[self._diag, self._diag] += damping
        dq = _cholesky_solve(hessian, gradient)

        at_limit = 0
        if cfg.resolve_at_limits:
            new_theta = theta + dq[6:]
            outside = (new_theta < self._lower) | (new_theta > self._upper)
            if outside.any():
                fixed = np.flatnonzero(outside)
                free = np.concatenate([np.arange(6), 6 + np.flatnonzero(~outside)])
                dq_fixed = (
                    np.clip(new_theta[fixed], self._lower[fixed], self._upper[fixed]) - theta[fixed]
                )
                # Move the fixed joints' motion to the right-hand side; solve for the rest.
                rhs = jw[free] @ (err - jac[:, 6 + fixed] @ dq_fixed)
                dq = np.zeros_like(dq)
                dq[free] = _cholesky_solve(hessian[np.ix_(free, free)], rhs)
                dq[6 + fixed] = dq_fixed
                at_limit = len(fixed)

        scale = 1.0
        rotation_step = float(np.abs(dq[3:]).max())
        if rotation_step > cfg.max_joint_step_rad:
            scale = cfg.max_joint_step_rad / rotation_step
        base_step = float(np.sqrt(dq[:3] @ dq[:3]))
        if base_step * scale > cfg.max_base_step_m:
            scale = cfg.max_base_step_m / base_step
        if scale < 1.0:
            # Uniform scaling keeps the direction and, the limits being a box, stays inside.
            dq *= scale
        return dq, at_limit

    def _limit_multiplier(self, theta: Vec, gradient: Vec) -> Vec:
        """Chan–Dubey weight ``1 + |∂H/∂θ|`` for joints pushed toward a limit, else 1."""
        to_upper = np.maximum(self._upper - theta, 1e-12)
        to_lower = np.maximum(theta - self._lower, 1e-12)
        away_from_centre = to_lower - to_upper  # 2θ − θ_max − θ_min
        dh = self._range_sq * away_from_centre / (4.0 * to_upper**2 * to_lower**2)
        toward_limit = away_from_centre * gradient > 0.0
        return np.where(toward_limit, np.minimum(1.0 + np.abs(dh), LIMIT_WEIGHT_CAP), 1.0)

    def _segment_norms(self) -> Vec:
        if not len(self._seg_starts):
            return np.zeros(0)
        task = self._err[: self._task_rows]
        return np.sqrt(np.add.reduceat(task * task, self._seg_starts))

    def _converged(self) -> bool:
        norms = self._segment_norms()
        return bool(np.all((norms <= self._seg_tol) | ~self._seg_active))

    def _residuals(self, targets: IkTargets) -> Mapping[str, ConstraintResidual]:
        norms = self._segment_norms()
        position: dict[str, float] = {}
        rotation: dict[str, float] = {}
        for (name, is_rot, _), norm in zip(self._segments, norms.tolist(), strict=True):
            (rotation if is_rot else position)[name] = norm
        out: dict[str, ConstraintResidual] = {}
        for name in self.constraint_names:
            if name == "joint_reference":
                ref_err = self._err[self._ref_rows]
                out[name] = ConstraintResidual(0.0, float(np.abs(ref_err).max()))
            elif (targets.com_position_m if name == "com" else targets.frame(name)) is not None:
                out[name] = ConstraintResidual(position.get(name, 0.0), rotation.get(name, 0.0))
        return MappingProxyType(out)


def _cholesky_solve(matrix: Vec, rhs: Vec) -> Vec:
    """Solve ``matrix x = rhs`` for a symmetric positive-definite ``matrix``.

    Calls LAPACK ``potrf``/``potrs`` (what ``scipy.linalg.cho_factor`` and
    ``cho_solve`` wrap) directly: the wrappers' argument checks cost more than
    the factorisation of a 40×40 matrix.
    """
    factor, info = lapack.dpotrf(matrix, lower=False, clean=False)
    if info != 0:
        # W_n > 0 makes H positive definite; only reachable with non-finite input.
        raise np.linalg.LinAlgError(f"H is not positive definite (potrf info {info})")
    solution, info = lapack.dpotrs(factor, rhs, lower=False)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info {info})")
    return np.asarray(solution)


def targets_from_posture(robot: RobotModel, q: Vec, data: pin.Data | None = None) -> IkTargets:
    """Targets that configuration ``q`` satisfies exactly (forward kinematics).

    Useful as the robot's initial end-effector poses (retargeting) and to
    generate reachable targets in tests.
    """
    model = robot.model
    data = data if data is not None else model.createData()
    q = np.asarray(q, dtype=float)
    com = np.array(pin.centerOfMass(model, data, q, False))  # runs forward kinematics
    pin.updateFramePlacements(model, data)
    poses = {}
    for key in FRAME_KEYS:
        placement = data.oMf[robot.frame_ids[key]]
        poses[key] = FrameTarget(np.array(placement.translation), np.array(placement.rotation))
    return IkTargets(
        com_position_m=com,
        left_foot=poses["left_foot"],
        right_foot=poses["right_foot"],
        left_hand=poses["left_hand"],
        right_hand=poses["right_hand"],
        head=poses["head"],
        base=poses["base"],
        joint_reference_rad=None,
    )


__all__ = [
    "FRAME_ROWS",
    "ConstraintResidual",
    "FrameTarget",
    "IkConfig",
    "IkResult",
    "IkTargets",
    "WholeBodyIK",
    "ik_targets_from_whole_body_targets",
    "quaternion_xyzw_from_rotation",
    "rotation_from_quaternion_xyzw",
    "targets_from_posture",
    "validate_rotation",
]
