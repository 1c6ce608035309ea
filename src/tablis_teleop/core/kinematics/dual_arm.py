r"""Task-oriented dual-arm mode (thesis 6.4): the hands move as one rigid object.

On activation the relative pose of the two hand targets is frozen::

    L_T_R = W_T_L⁻¹ · W_T_R                      (left hand → right hand)

together with the pose of an *object frame* ``O`` (the midpoint frame of the
two hands: mean position, rotation half-way along the geodesic from ``R_L``
to ``R_R``) relative to the operator's midpoint frame ``M``::

    M_T_O = M(t₀)⁻¹ · O(t₀),    O_T_L = O(t₀)⁻¹ · W_T_L(t₀),   O_T_R = O(t₀)⁻¹ · W_T_R(t₀)

Each cycle the object frame follows the operator's mean hand motion and the
hands are placed rigidly on it::

    O(t) = M_op(t) · M_T_O,    W_T_L = O(t) · O_T_L,    W_T_R = O(t) · O_T_R

so ``W_T_L⁻¹ W_T_R = O_T_L⁻¹ O_T_R = L_T_R`` whatever the two operator hands
do independently (their difference is ignored; only their mean moves the
object). At activation ``O(t₀) = O_out(t₀)``, so the output does not jump.

On release the output blends from the coupled pair to the independent
operator targets over ``release_blend_s`` (default 0.5 s) with a C¹ smoothstep
weight ``s = 3u² − 2u³``, ``u = τ / release_blend_s``: positions linearly,
rotations along the geodesic. Re-activation during a blend freezes the pair
being output at that instant, so it does not jump either.

Frames: world frame, positions in m, rotation matrices hand → world.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.config import require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkTargets, validate_rotation

Vec = NDArray[np.float64]
#: A rigid transform as a 4×4 homogeneous matrix (frame → world).
Transform = NDArray[np.float64]


@dataclass(frozen=True)
class DualArmConfig:
    """Settings of the dual-arm coupling.

    Attributes:
        release_blend_s: time to blend from the coupled to the independent targets (s).

    """

    release_blend_s: float = 0.5

    def __post_init__(self) -> None:
        require(
            self.release_blend_s >= 0.0 and np.isfinite(self.release_blend_s),
            type(self).__name__, "release_blend_s", self.release_blend_s, "must be finite, >= 0",
        )  # fmt: skip


def transform(position_m: object, rotation: object) -> Transform:
    """4×4 homogeneous transform from a (3,) position and a (3, 3) rotation."""
    t = np.eye(4)
    t[:3, :3] = np.asarray(rotation, dtype=float)
    t[:3, 3] = np.asarray(position_m, dtype=float)
    return t


def inverse(t: Transform) -> Transform:
    """Inverse of a rigid transform."""
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def interpolate(a: Transform, b: Transform, s: float) -> Transform:
    """Pose a fraction ``s`` of the way from ``a`` to ``b`` (linear position, geodesic rotation)."""
    rotation = a[:3, :3] @ pin.exp3(s * pin.log3(a[:3, :3].T @ b[:3, :3]))
    return transform((1.0 - s) * a[:3, 3] + s * b[:3, 3], rotation)


def midpoint(left: Transform, right: Transform) -> Transform:
    """The object frame of a hand pair: mean position, half-way rotation."""
    return interpolate(left, right, 0.5)


def relative_pose(left: Transform, right: Transform) -> Transform:
    """``L_T_R``: the right hand's pose in the left hand's frame."""
    return inverse(left) @ right


def _validated(name: str, t: Transform) -> Transform:
    t = np.asarray(t, dtype=float)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise InputRejected(name, np.asarray(t).tolist(), "non-finite or not a (4, 4) transform")
    validate_rotation(f"{name}.rotation", t[:3, :3])
    return t


def _smoothstep(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


class DualArmCoupler:
    """Turns two independent operator hand targets into a rigid pair (see module docstring).

    Call :meth:`step` every cycle with the operator's hand targets and whether
    the mode is on. While it is off (and no release blend runs) the targets
    pass through unchanged.
    """

    def __init__(self, config: DualArmConfig | None = None) -> None:
        self.config = config or DualArmConfig()
        self.reset()

    def reset(self) -> None:
        """Mode off, nothing frozen, no blend."""
        self.active = False
        self.left_T_right: Transform | None = None
        self._midpoint_T_object: Transform | None = None
        self._object_T_left: Transform | None = None
        self._object_T_right: Transform | None = None
        self._release_from: tuple[Transform, Transform] | None = None
        self._release_elapsed_s = 0.0
        self._last_output: tuple[Transform, Transform] | None = None

    @property
    def blending(self) -> bool:
        """A release blend is running."""
        return self._release_from is not None

    def activate(self, left: Transform, right: Transform,
                 operator_left: Transform, operator_right: Transform) -> None:  # fmt: skip
        """Freeze the pair ``(left, right)`` (e.g. the measured hands) as the carried object.

        ``operator_left/right`` are the operator targets at this instant: the
        object frame then follows their midpoint from here on.

        Raises:
            InputRejected: a non-finite or non-rigid transform (state unchanged).

        """
        left, right = _validated("left_hand", left), _validated("right_hand", right)
        op_mid = midpoint(_validated("left_hand", operator_left),
                          _validated("right_hand", operator_right))  # fmt: skip
        obj = midpoint(left, right)
        self.left_T_right = relative_pose(left, right)
        self._midpoint_T_object = inverse(op_mid) @ obj
        self._object_T_left = inverse(obj) @ left
        self._object_T_right = inverse(obj) @ right
        self._release_from = None
        self.active = True

    def step(self, left: Transform, right: Transform, active: bool,
             dt: float) -> tuple[Transform, Transform]:  # fmt: skip
        """One cycle: operator hand targets (4×4, world) → the pair to command.

        Args:
            left: the operator's left hand target this cycle.
            right: the operator's right hand target this cycle.
            active: the dual-arm mode is on. A rising edge freezes the pair
                being output now (the operator targets, or the blend in progress).
            dt: cycle length (s), advances the release blend.

        Raises:
            InputRejected: non-finite or non-rigid targets (the state is unchanged).
            ValueError: ``dt`` not finite or < 0.

        """
        if not (np.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be finite and >= 0, got {dt}")
        left, right = _validated("left_hand", left), _validated("right_hand", right)
        if active and not self.active:
            base = self._last_output if self.blending and self._last_output else (left, right)
            self.activate(base[0], base[1], left, right)
        elif not active and self.active:
            self.active = False
            self._release_from = self._coupled(left, right)
            self._release_elapsed_s = 0.0
        if self.active:
            out = self._coupled(left, right)
        elif self._release_from is not None:
            self._release_elapsed_s += dt
            blend = self.config.release_blend_s
            s = 1.0 if blend <= 0.0 else _smoothstep(self._release_elapsed_s / blend)
            # The coupled pair keeps following the operator's mean while it fades out.
            coupled = self._coupled(left, right)
            out = (interpolate(coupled[0], left, s), interpolate(coupled[1], right, s))
            if s >= 1.0:
                self._release_from = None
        else:
            out = (left, right)
        self._last_output = out
        return out

    def _coupled(self, left: Transform, right: Transform) -> tuple[Transform, Transform]:
        assert self._midpoint_T_object is not None  # set by activate()
        assert self._object_T_left is not None and self._object_T_right is not None
        obj = midpoint(left, right) @ self._midpoint_T_object
        return obj @ self._object_T_left, obj @ self._object_T_right

    def apply(self, targets: IkTargets, active: bool, dt: float) -> IkTargets:
        """:meth:`step` on the hand targets of ``targets`` (other fields unchanged).

        Targets without both hands pass through (and count as the mode being off).
        """
        lh, rh = targets.left_hand, targets.right_hand
        if lh is None or rh is None or lh.position_m is None or rh.position_m is None:
            if self.active:
                self.active = False
                self._release_from = None
            return targets
        left, right = self.step(
            transform(lh.position_m, lh.rotation), transform(rh.position_m, rh.rotation), active, dt
        )
        return dataclasses.replace(
            targets,
            left_hand=FrameTarget(left[:3, 3].copy(), left[:3, :3].copy()),
            right_hand=FrameTarget(right[:3, 3].copy(), right[:3, :3].copy()),
        )


__all__ = [
    "DualArmConfig",
    "DualArmCoupler",
    "interpolate",
    "inverse",
    "midpoint",
    "relative_pose",
    "transform",
]
