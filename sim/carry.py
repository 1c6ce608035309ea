"""Dual-arm carry experiment (thesis 6.4) in one process: plain vs task-oriented hand targets.

The robot (``table_carry`` scene) stands with its hands at their initial
poses, about 0.9 m apart, which is just wider than the 0.8 m pallet. After
``settle_s`` the pallet is placed between the hands (its base 3 cm below
them, centred between them so that its weight puts no pitching moment on the
wrists, just in front of the table's edge) and **grasped**: each hand link is
tied to the pallet by a PyBullet ``JOINT_FIXED`` constraint at their current
relative pose (no finger model: the grasp is rigid, as a firm two-handed
grip), and collisions between the pallet and the robot are switched off (the
hands sit inside the grasp, the deck passes through the torso's collision
boxes). An object placed 15 cm further forward pitched the wrists down onto
the table within 0.3 s: Talos' wrists cannot hold that moment.
``base_motion`` adds a scripted motion of the feet and COM (``sim.motions``,
e.g. the single forward step) under the carry; the hand targets stay in the
world frame. The
constraint force of each grasp (``getConstraintState``, world axes) is what
an ideal wrist F/T sensor would read.

From the grasp on, the operator lifts and sways the object (``z`` and ``x``
sinusoids) but each hand's target reaches the slave through its own
link-like delay (an independent bounded random walk per hand) plus white
position noise, so the two targets disagree about the object's pose:

* ``plain``: the two targets go to the IK independently (plain bilateral
  control); their disagreement is fought out through the rigid object as
  internal force;
* ``task``: :class:`~tablis_teleop.core.kinematics.dual_arm.DualArmCoupler`,
  activated at the grasp with the pair of hand poses held then, makes them a
  rigid pair following the mean of the two targets (what ``ik_smoother``
  does while ``/teleop/mode`` has ``dual_arm`` on).

Internal force: with ``u`` the unit vector from the left to the right hand
and ``F_L, F_R`` the forces the hands exert on the object,
``f_int = ½ (F_R − F_L)·u`` (> 0: the hands pull the object apart, < 0: they
squeeze it). It is reported averaged over ``LOWPASS_S`` (0.1 s), since the
raw constraint force chatters from one solver step to the next. Oscillation
is its standard deviation; growth is the ratio of that over the last third
of the carry to that over the first third (> 1: growing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from sim.grasp import grasp_between_hands, grasp_forces_n
from sim.motions import MotionConfig, make_motion
from sim.scenarios import CONTROL_PERIOD_S, SlaveLoop
from sim.world import NS_PER_S, WorldConfig
from tablis_teleop.core.kinematics.dual_arm import DualArmCoupler, transform
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkTargets

MODES = ("plain", "task")
#: Averaging window of the reported internal force (s): PyBullet's constraint
#: force jumps from step to step; its sub-10 Hz part is what loads the arms.
LOWPASS_S = 0.1
#: Object base frame below the hands' midpoint at the grasp (m), so that its deck is
#: above them: the hands hold the runners (0-9.5 cm above the base).


@dataclass(frozen=True)
class CarryConfig:
    """One carry run (defaults: 7 kg pallet, ~0.05-0.3 s link delays)."""

    mode: str = "task"
    settle_s: float = 1.0
    carry_s: float = 6.0
    lift_amplitude_m: float = 0.03
    sway_amplitude_m: float = 0.04  # sideways (along the hand-to-hand axis)
    motion_frequency_hz: float = 0.4
    delay_min_s: float = 0.05
    delay_max_s: float = 0.3
    delay_drift_hz: tuple[float, float] = (
        0.05,
        0.3,
    )  # range of each delay's drift frequencies
    noise_m: float = 0.001
    seed: int = 0
    object_name: str = "pallet"
    grasp_max_force_n: float = 5000.0
    #: Feet and COM from a scripted motion (e.g. a single step) while carrying; None: stand.
    base_motion: MotionConfig | None = None
    world: WorldConfig = field(default_factory=lambda: WorldConfig(scene="table_carry"))

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")


@dataclass(frozen=True)
class CarryResult:
    """Outcome of :func:`run_carry` (forces in N, times in s)."""

    mode: str
    fallen: bool
    dropped: bool
    t_s: np.ndarray
    internal_force_n: np.ndarray
    internal_vector_n: np.ndarray  # ½ (F_R − F_L), (n, 3): the whole equal-and-opposite part
    hand_load_n: np.ndarray  # total vertical force the hands hold the object with
    touching: np.ndarray  # the object touches something besides the hands (table, floor)

    @property
    def internal_lowpass_n(self) -> np.ndarray:
        """Internal force averaged over ``LOWPASS_S`` (the solver's per-step chatter removed)."""
        n = max(1, round(LOWPASS_S / CONTROL_PERIOD_S))
        f = self.internal_force_n
        return np.convolve(f, np.ones(n) / n, mode="valid") if len(f) >= n else f

    @property
    def internal_mean_n(self) -> float:
        """Mean internal force over the carry."""
        return float(np.mean(self.internal_force_n))

    @property
    def internal_std_n(self) -> float:
        """Standard deviation of the low-passed internal force (its oscillation)."""
        return float(np.std(self.internal_lowpass_n))

    @property
    def internal_peak_n(self) -> float:
        """Largest |low-passed internal force|."""
        return float(np.max(np.abs(self.internal_lowpass_n)))

    @property
    def growth(self) -> float:
        """Std of the last third over the first third of the low-passed force (> 1: growing)."""
        f = self.internal_lowpass_n
        n = len(f) // 3
        return float(np.std(f[-n:]) / max(np.std(f[:n]), 1e-9))


class _Operator:
    """The operator's two hand targets as seen by the slave: delayed independently, noisy."""

    def __init__(self, config: CarryConfig, initial: IkTargets, t0_s: float) -> None:
        self.c = config
        self.initial = initial
        self.t0_s = t0_s
        self.rng = np.random.default_rng(config.seed)
        # Each hand's delay drifts smoothly within [min, max] (two sinusoids of random
        # frequency and phase per hand): a link whose latency wanders, independently per hand.
        self.drift_hz = self.rng.uniform(*config.delay_drift_hz, (2, 2))
        self.drift_phase = self.rng.uniform(0.0, 2.0 * math.pi, (2, 2))
        self.coupler = DualArmCoupler() if config.mode == "task" else None
        self.hold = (
            transform(initial.left_hand.position_m, initial.left_hand.rotation),
            transform(initial.right_hand.position_m, initial.right_hand.rotation),
        )

    def _object_offset_m(self, t_s: float) -> np.ndarray:
        c = self.c
        tau = max(t_s - self.t0_s, 0.0)
        ramp = min(tau / 1.0, 1.0)  # amplitude ramped in over 1 s: the motion starts at rest
        w = 2.0 * math.pi * c.motion_frequency_hz
        return ramp * np.array([0.0, c.sway_amplitude_m * math.sin(w * tau),
                                c.lift_amplitude_m * (1.0 - math.cos(w * tau))])  # fmt: skip

    def __call__(self, t_s: float, initial: IkTargets, dt: float) -> IkTargets:
        c = self.c
        if t_s < self.t0_s:
            return initial
        wave = np.sin(2.0 * math.pi * self.drift_hz * t_s + self.drift_phase).mean(axis=1)
        delay_s = c.delay_min_s + 0.5 * (1.0 + wave) * (c.delay_max_s - c.delay_min_s)
        hands = []
        for k, base in enumerate(self.hold):
            pose = base.copy()
            pose[:3, 3] += self._object_offset_m(t_s - delay_s[k])
            pose[:3, 3] += c.noise_m * self.rng.standard_normal(3)
            hands.append(pose)
        if self.coupler is not None:
            if not self.coupler.active:
                self.coupler.activate(self.hold[0], self.hold[1], hands[0], hands[1])
            hands = list(self.coupler.step(hands[0], hands[1], True, dt))
        return replace(
            initial,
            left_hand=FrameTarget(hands[0][:3, 3].copy(), hands[0][:3, :3].copy()),
            right_hand=FrameTarget(hands[1][:3, 3].copy(), hands[1][:3, :3].copy()),
        )


def run_carry(config: CarryConfig) -> CarryResult:
    """Stand ``settle_s``, grasp, carry ``carry_s`` under the disturbed targets (see module)."""
    loop = SlaveLoop(config.world)  # fresh: the grasp constraints outlive a reset
    world = loop.world
    operator = _Operator(config, loop.initial_targets, config.settle_s)
    base_motion = make_motion(config.base_motion) if config.base_motion is not None else None

    def motion(t_s: float, initial: IkTargets) -> IkTargets:
        base = base_motion(t_s, initial) if base_motion is not None else initial
        return operator(t_s, base, loop.dt)

    while world.t_s < config.settle_s:
        loop.cycle(motion)
    constraints = grasp_between_hands(world, config.object_name, config.grasp_max_force_n)
    pb = world._pb
    body = world.object_ids[config.object_name]
    t, internal, internal_vector, load, touching = [], [], [], [], []
    end_ns = world.t_ns + round(config.carry_s * NS_PER_S)
    dropped = False
    while world.t_ns < end_ns and not world.fallen:
        loop.cycle(motion)
        frames = world.frame_poses()
        p_l, p_r = frames["left_hand"].position_m, frames["right_hand"].position_m
        axis = p_r - p_l
        # The hands push the object with the opposite of the object's push on them.
        f_l, f_r = (-f for f in grasp_forces_n(world, constraints))
        u = axis / float(np.linalg.norm(axis))
        t.append(world.t_s)
        internal.append(0.5 * float((f_r - f_l) @ u))
        internal_vector.append(0.5 * (f_r - f_l))
        load.append(float(f_l[2] + f_r[2]))
        touching.append(len(pb.getContactPoints(bodyA=body)) > 0)
        if pb.getBasePositionAndOrientation(body)[0][2] < 0.5:
            dropped = True
            break
    return CarryResult(
        mode=config.mode, fallen=bool(world.fallen), dropped=dropped, t_s=np.asarray(t),
        internal_force_n=np.asarray(internal),
        internal_vector_n=np.asarray(internal_vector).reshape(-1, 3), hand_load_n=np.asarray(load),
        touching=np.asarray(touching, dtype=bool),
    )  # fmt: skip


__all__ = [
    "MODES",
    "CarryConfig",
    "CarryResult",
    "grasp_between_hands",
    "grasp_forces_n",
    "run_carry",
]
