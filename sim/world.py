"""The slave world in PyBullet: the humanoid of a robot YAML, a scene, its sensors. No ROS.

:class:`HumanoidWorld` steps 1 kHz rigid-body physics (DIRECT mode, no GUI)
and models the robot's own hardware:

* **Joint servos**: every actuated joint (IK joints and locked ones such as
  grippers) is a PD position servo computed each physics step,
  ``τ = Kp (q_ref − q) + Kd (q̇_ref − q̇)``, clipped to the URDF effort limit,
  applied as a joint torque (Bullet's velocity motors are switched off).
  Gains from :func:`sim.robot.pd_gains`, damping capped jointly by
  :func:`sim.robot.cap_coupled_damping`. The reference is held between
  commands (zero-order hold).
* **6-axis force/torque sensors** at both soles and both wrists (the frames
  of the robot YAML). Each reports the contact wrench the environment
  exerts on the rigid body below the sensor, summed over Bullet's contact
  points (normal force and both friction directions), about the sensor
  origin: ``F = Σ f_k``, ``τ = Σ (p_k − o) × f_k``, in world axes and in the
  sensor frame. This is what an ideal sensor between ankle and sole would
  read, minus the sole plate's own weight: unlike a joint-reaction sensor
  (``enableJointForceTorqueSensor``) it is not disturbed by the foot's
  inertia and gravity, so standing still the two soles read exactly the
  robot's weight (tested). "The body below the sensor" is the subtree after
  the last actuated joint above the frame (ankle roll; wrist joint, with the
  held gripper).
* **IMU** on the pelvis (floating-base link): attitude, angular velocity and
  specific force ``a − g`` in the pelvis frame (an ideal, bias-free unit).
* **Measured ZMP** from the two foot wrenches, per-foot contact state
  (``F_z`` above ``foot_contact_threshold_n``).
* **Ground truth** (evaluation only): base pose and twist, COM and its
  velocity (Pinocchio on the simulated state), the support polygon (hull of
  the sole polygons of the feet in contact), the measured ZMP's margin in
  it, torso tilt and a latched **fall** (pelvis below
  ``fall_pelvis_height_ratio`` of its initial height above the floor, or
  tilted more than ``fall_tilt_rad``).

Time is an integer nanosecond counter advanced by :meth:`step`; nothing here
reads a clock. Pushes are forces on the pelvis over a duration
(:meth:`push`), i.e. an impulse in N·s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
from pybullet_utils.bullet_client import BulletClient

from sim.robot import (
    PdGainsConfig,
    cap_coupled_damping,
    floating_base_mobility,
    free_swing_inertia,
    pd_gains,
    prepare_urdf,
)
from sim.scene import SceneConfig, SceneObject, load_scene, parse_overrides
from tablis_teleop.core.balance.support_region import ConvexPolygon
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.robot_model import (
    DEFAULT_ROBOT,
    END_EFFECTORS,
    FEET,
    RobotModel,
    load_robot,
    load_robot_config,
    resolve_robot_yaml,
)
from tablis_teleop.core.stabilizer.types import (
    FallReason,
    ImuSample,
    SlaveGroundTruth,
    SlaveSensors,
)
from tablis_teleop.core.stabilizer.wrench import wrench_from_point_forces, zmp_from_wrenches
from tablis_teleop.core.types import LimbWrench, Pose, Vec

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class WorldConfig:
    """Physics, robot and scene of one slave world."""

    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    scene: str = param("flat", "scene: sim/scenes/<name>.yaml or a path")
    scene_parameters: tuple[str, ...] = param((), "scene parameter overrides NAME=NUMBER")
    physics_dt_s: float = param(0.001, "physics step (s)", lo=1e-4, hi=0.01)
    solver_iterations: int = param(50, "Bullet constraint-solver iterations", lo=5, hi=500)
    gravity_mps2: float = param(9.81, "gravity (m/s^2)", lo=0.0, hi=20.0)
    sole_collision: str = param(
        "box", "foot collision: box (sole polygon) or urdf meshes", choices=("box", "urdf")
    )
    sole_box_thickness_m: float = param(0.02, "sole box thickness (m)", lo=0.001, hi=0.2)
    foot_friction: float = param(1.0, "lateral friction of the soles", lo=0.0, hi=10.0)
    pd: PdGainsConfig = field(default_factory=PdGainsConfig)
    foot_contact_threshold_n: float = param(20.0, "foot in contact above this Fz (N)", lo=0.0)
    hand_contact_threshold_n: float = param(5.0, "hand in contact above this |F| (N)", lo=0.0)
    fall_pelvis_height_ratio: float = param(
        0.6, "fall when the pelvis is below this fraction of its initial height", lo=0.05, hi=0.99
    )
    fall_tilt_rad: float = param(
        0.7, "fall when the pelvis tilts more than this (rad)", lo=0.05, hi=math.pi
    )

    def __post_init__(self) -> None:
        # Check the robot and scene files when the configuration is built (the
        # orchestrator does so before it starts anything), naming file and key.
        try:
            load_robot_config(resolve_robot_yaml(self.robot))
            load_scene(self.scene, parse_overrides(self.scene_parameters, "scene_parameters"))
        except ConfigError as exc:
            key = "robot" if exc.source.endswith(str(resolve_robot_yaml(self.robot))) else "scene"
            if exc.source == "scene_parameters":
                key = exc.key
            raise ConfigError(
                "WorldConfig", key, getattr(self, key.split("[")[0]), str(exc)
            ) from exc


@dataclass
class _Push:
    force_n: Vec
    remaining_steps: int


def _cross(a: Vec, b: Vec) -> Vec:
    """3-vector cross product (``np.cross`` costs ~20 µs of argument handling per call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _quat_rotate(quaternion_xyzw: Vec, vector: Vec) -> Vec:
    """Rotate ``vector`` by a unit quaternion (x, y, z, w)."""
    q = np.asarray(quaternion_xyzw, dtype=float)
    u, w = q[:3], q[3]
    v = np.asarray(vector, dtype=float)
    return v + 2.0 * _cross(u, _cross(u, v) + w * v)


def _rotation(quaternion_xyzw: Vec) -> Vec:
    return np.asarray(pybullet.getMatrixFromQuaternion(quaternion_xyzw)).reshape(3, 3)


class HumanoidWorld:
    """One PyBullet world: robot + scene + sensors (see module docstring).

    Args:
        config: physics, robot and scene settings.
        robot: an already loaded robot (else ``config.robot`` is loaded).
        scene: an already loaded scene (else ``config.scene`` is loaded).
        cache_dir: where the patched URDF goes (default ``build/sim_cache``).

    Raises:
        ConfigError: a bad robot or scene YAML (file and key named), or a
            robot frame the simulation cannot attach a sensor to.

    """

    def __init__(
        self,
        config: WorldConfig | None = None,
        robot: RobotModel | None = None,
        scene: SceneConfig | None = None,
        cache_dir: Path | None = None,
    ) -> None:
        self.config = config or WorldConfig()
        c = self.config
        self.robot = robot if robot is not None else load_robot(c.robot)
        overrides = parse_overrides(c.scene_parameters, "sim world config")
        self.scene = scene if scene is not None else load_scene(c.scene, overrides)
        self.dt_s = c.physics_dt_s
        self.dt_ns = round(c.physics_dt_s * NS_PER_S)
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        self._pb = self._client
        self._pb.setGravity(0.0, 0.0, -c.gravity_mps2)
        self._pb.setPhysicsEngineParameter(
            fixedTimeStep=c.physics_dt_s, numSolverIterations=c.solver_iterations
        )
        self._build_floor()
        self.object_ids: dict[str, int] = {}
        for obj in self.scene.objects:
            self.object_ids[obj.name] = self._build_object(obj)
        self.urdf_path = prepare_urdf(
            self.robot, cache_dir, c.sole_collision, c.sole_box_thickness_m
        )
        self._load_robot()
        self._pin_data = self.robot.model.createData()
        self.t_ns = 0
        self.reset()

    # ------------------------------------------------------------------ building

    def _build_floor(self) -> None:
        pb = self._pb
        self.floor_id = pb.createMultiBody(0.0, pb.createCollisionShape(pybullet.GEOM_PLANE))
        pb.changeDynamics(
            self.floor_id,
            -1,
            lateralFriction=self.scene.floor.friction,
            restitution=self.scene.floor.restitution,
        )

    def _build_object(self, obj: SceneObject) -> int:
        pb = self._pb
        n = len(obj.parts)
        half = [list(0.5 * np.asarray(p.size_m)) for p in obj.parts]
        offsets = [list(p.offset_m) for p in obj.parts]
        orientations = [list(pb.getQuaternionFromEuler(p.rpy_rad)) for p in obj.parts]
        collision = pb.createCollisionShapeArray(
            [pybullet.GEOM_BOX] * n,
            halfExtents=half,
            collisionFramePositions=offsets,
            collisionFrameOrientations=orientations,
        )
        visual = pb.createVisualShapeArray(
            [pybullet.GEOM_BOX] * n,
            halfExtents=half,
            visualFramePositions=offsets,
            visualFrameOrientations=orientations,
            rgbaColors=[list(obj.color_rgba)] * n,
        )
        body = pb.createMultiBody(
            obj.mass_kg,
            collision,
            visual,
            list(obj.base_position_m()),
            pb.getQuaternionFromEuler((0.0, 0.0, obj.yaw_rad)),
        )
        dynamics: dict[str, float] = {"lateralFriction": obj.friction}
        if obj.contact_stiffness_npm > 0.0:
            dynamics["contactStiffness"] = obj.contact_stiffness_npm
            dynamics["contactDamping"] = obj.contact_damping_nspm
        pb.changeDynamics(body, -1, **dynamics)
        return int(body)

    def _load_robot(self) -> None:
        pb, robot, source = self._pb, self.robot, self.robot.source
        self.robot_id = pb.loadURDF(
            str(self.urdf_path), useFixedBase=False, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
        )
        n_links = pb.getNumJoints(self.robot_id)
        infos = [pb.getJointInfo(self.robot_id, j) for j in range(n_links)]
        joint_index = {info[1].decode(): j for j, info in enumerate(infos)}
        link_index = {info[12].decode(): j for j, info in enumerate(infos)}
        self._parent = [int(info[16]) for info in infos]
        # The IMU sits on the pelvis frame of the robot YAML, rigidly attached to the root link.
        base_frame = robot.model.frames[robot.frame_ids["base"]]
        if base_frame.parentJoint != 1:
            raise ConfigError(
                source,
                "frames.base",
                robot.config.frames.base,
                "the pelvis (IMU) frame must be fixed to the floating-base link",
            )
        self._pelvis_in_root = (
            tuple(base_frame.placement.translation),
            tuple(pin.Quaternion(base_frame.placement.rotation).coeffs()),
        )
        locked = tuple(robot.locked_joint_values_rad)
        self.joint_names: tuple[str, ...] = (*robot.joint_names, *locked)
        missing = [name for name in self.joint_names if name not in joint_index]
        if missing:
            raise ConfigError(source, "urdf", missing, "joints missing from the simulated URDF")
        self._joints = [joint_index[name] for name in self.joint_names]
        self._effort = np.array([infos[j][10] for j in self._joints], dtype=float)
        if not np.all(self._effort > 0.0):
            bad = [n for n, e in zip(self.joint_names, self._effort, strict=True) if e <= 0.0]
            raise ConfigError(source, "urdf", bad, "joints without an effort limit")
        inertia = np.empty(len(self._joints))
        inertia[: robot.n_joints] = free_swing_inertia(robot)
        for k, j in enumerate(self._joints[robot.n_joints :], start=robot.n_joints):
            mass, _, local_inertia, local_pos = pb.getDynamicsInfo(self.robot_id, j)[:4]
            inertia[k] = max(local_inertia) + mass * float(np.dot(local_pos, local_pos))
        self.kp, self.kd = pd_gains(self._effort, inertia, self.dt_s, self.config.pd)
        # The locked joints (grippers) sit outside the floating-base mode check.
        n = robot.n_joints
        self.kd[:n] = cap_coupled_damping(
            self.kd[:n], floating_base_mobility(robot), self.dt_s, self.config.pd
        )
        # Bullet's default velocity motors would fight the servo torques.
        pb.setJointMotorControlArray(
            self.robot_id, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joints)
        )
        dyn = pb.getDynamicsInfo(self.robot_id, -1)
        self._base_inertial = (tuple(dyn[3]), tuple(dyn[4]))
        self._frame_links: dict[str, int] = {}
        self._limb_of_link: dict[int, str] = {}
        ik_joint_links = {joint_index[name] for name in robot.joint_names}
        for limb in END_EFFECTORS:
            frame = getattr(robot.config.frames, limb)
            if frame not in link_index:
                raise ConfigError(
                    source,
                    f"frames.{limb}",
                    frame,
                    "the sim needs this frame to be an URDF link (sensor frame)",
                )
            link = link_index[frame]
            self._frame_links[limb] = link
            top = link
            while top >= 0 and top not in ik_joint_links:
                top = self._parent[top]
            if top < 0:
                raise ConfigError(source, f"frames.{limb}", frame, "no actuated joint above it")
            for j in range(n_links):
                k = j
                while k >= 0 and k != top:
                    k = self._parent[k]
                if k == top:
                    self._limb_of_link[j] = limb
        for limb in FEET:
            for link, owner in self._limb_of_link.items():
                if owner == limb:
                    pb.changeDynamics(
                        self.robot_id, link, lateralFriction=self.config.foot_friction
                    )
        self._sensor_links = [self._frame_links[limb] for limb in END_EFFECTORS]

    # ------------------------------------------------------------------ state

    def reset(self, q: Vec | None = None) -> None:
        """Place the robot at rest in configuration ``q`` (default: initial posture at the start).

        ``q`` is a Pinocchio configuration (nq) of the robot model; the scene's
        ``robot_start`` is applied to the default. Servo references are set to
        it, time restarts at 0, a fall is cleared.
        """
        robot = self.robot
        if q is None:
            q = np.array(robot.q_initial, dtype=float)
            start = self.scene.robot_start
            yaw = pin.utils.rpyToMatrix(0.0, 0.0, start.yaw_rad)
            base = pin.XYZQUATToSE3(q[:7])
            moved = pin.SE3(yaw, np.array([*start.position_m, 0.0])) * base
            q[:7] = pin.SE3ToXYZQUAT(moved)
        q = np.asarray(q, dtype=float)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            raise InputRejected("q", q.tolist()[:8], f"expected {robot.nq} finite values")
        pb = self._pb
        joint_q = np.concatenate([q[7:], np.array(list(robot.locked_joint_values_rad.values()))])
        for j, value in zip(self._joints, joint_q, strict=True):
            pb.resetJointState(self.robot_id, j, float(value), 0.0)
        position, orientation = pb.multiplyTransforms(q[:3], q[3:7], *self._base_inertial)
        pb.resetBasePositionAndOrientation(self.robot_id, position, orientation)
        pb.resetBaseVelocity(self.robot_id, [0.0] * 3, [0.0] * 3)
        self.q_ref = joint_q.copy()
        self.qd_ref = np.zeros_like(joint_q)
        self.tau = np.zeros_like(joint_q)
        self.t_ns = 0
        self._pushes: list[_Push] = []
        self._fall = (FallReason.NONE, 0.0)
        self._read_joints()
        # Heights are world z: the floor is z = 0 and a 0.07 m step is far from a fall.
        self._initial_pelvis_height_m = float(self.base_pose().position_m[2])
        self._previous_base_velocity = np.zeros(3)
        self._base_acceleration = np.zeros(3)

    def _read_joints(self) -> None:
        states = self._pb.getJointStates(self.robot_id, self._joints)
        self.q = np.fromiter((s[0] for s in states), float, len(states))
        self.qd = np.fromiter((s[1] for s in states), float, len(states))

    def set_joint_targets(
        self,
        positions_rad: Vec,
        velocities_radps: Vec | None = None,
        names: tuple[str, ...] | None = None,
    ) -> None:
        """Set the servo references of ``names`` (default: all of :attr:`joint_names`).

        Raises:
            InputRejected: unknown names, wrong sizes or non-finite values (nothing changes).

        """
        q = np.asarray(positions_rad, dtype=float).reshape(-1)
        v = np.zeros_like(q) if velocities_radps is None else np.asarray(velocities_radps, float)
        if names is None:
            index = np.arange(len(self.joint_names))
        else:
            lookup = self._name_lookup()
            unknown = [n for n in names if n not in lookup]
            if unknown:
                raise InputRejected("joint_names", unknown, "unknown joints")
            index = np.array([lookup[n] for n in names], dtype=np.int64)
        if q.shape != index.shape or v.reshape(-1).shape != index.shape:
            raise InputRejected("positions_rad", q.shape, f"expected {len(index)} values")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise InputRejected("positions_rad", q.tolist()[:8], "non-finite")
        self.q_ref[index] = q
        self.qd_ref[index] = v.reshape(-1)

    def _name_lookup(self) -> dict[str, int]:
        lookup = getattr(self, "_lookup", None)
        if lookup is None:
            lookup = {name: i for i, name in enumerate(self.joint_names)}
            self._lookup = lookup
        return lookup

    def push(self, force_n: Vec, duration_s: float) -> None:
        """Push the pelvis with ``force_n`` (world, N) for ``duration_s`` (impulse F · duration)."""
        force = np.asarray(force_n, dtype=float).reshape(3)
        steps = max(1, round(duration_s / self.dt_s))
        self._pushes.append(_Push(force, steps))

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps (servos, pushes, contacts, fall detection)."""
        pb = self._pb
        for _ in range(n_steps):
            self._read_joints()
            tau = self.kp * (self.q_ref - self.q) + self.kd * (self.qd_ref - self.qd)
            np.clip(tau, -self._effort, self._effort, out=tau)
            self.tau = tau
            pb.setJointMotorControlArray(
                self.robot_id, self._joints, pybullet.TORQUE_CONTROL, forces=tau
            )
            if self._pushes:
                com = pb.getBasePositionAndOrientation(self.robot_id)[0]
                for push in self._pushes:
                    pb.applyExternalForce(
                        self.robot_id, -1, push.force_n.tolist(), com, pybullet.WORLD_FRAME
                    )
                    push.remaining_steps -= 1
                self._pushes = [p for p in self._pushes if p.remaining_steps > 0]
            pb.stepSimulation()
            self.t_ns += self.dt_ns
        # The IMU's acceleration is the mean over the call (one control period).
        linear, _ = self._base_link_velocity()
        self._base_acceleration = (linear - self._previous_base_velocity) / (n_steps * self.dt_s)
        self._previous_base_velocity = linear
        self._read_joints()
        self._check_fall()

    # ------------------------------------------------------------------ kinematics

    def root_pose(self) -> Pose:
        """Pose of the URDF root link frame (Pinocchio's free-flyer) in world."""
        pb = self._pb
        position, orientation = pb.getBasePositionAndOrientation(self.robot_id)
        inv_pos, inv_orn = pb.invertTransform(*self._base_inertial)
        link_pos, link_orn = pb.multiplyTransforms(position, orientation, inv_pos, inv_orn)
        return Pose.of(link_pos, link_orn)

    def base_pose(self) -> Pose:
        """Pose of the pelvis frame (``frames.base`` of the robot YAML, the IMU) in world."""
        root = self.root_pose()
        position, orientation = self._pb.multiplyTransforms(
            root.position_m, root.quaternion_xyzw, *self._pelvis_in_root
        )
        return Pose.of(position, orientation)

    def _velocity_at(self, local_offset: Vec) -> tuple[Vec, Vec]:
        """World linear velocity of a point fixed to the root link (offset from its COM) and ω."""
        pb = self._pb
        linear, angular = pb.getBaseVelocity(self.robot_id)
        _, orientation = pb.getBasePositionAndOrientation(self.robot_id)
        offset = _quat_rotate(np.asarray(orientation), local_offset)
        omega = np.asarray(angular)
        return np.asarray(linear) + _cross(omega, offset), omega

    def _root_velocity(self) -> tuple[Vec, Vec]:
        """Linear velocity of the root link frame origin and angular velocity, world axes."""
        return self._velocity_at(-np.asarray(self._base_inertial[0]))

    def _base_link_velocity(self) -> tuple[Vec, Vec]:
        """Linear velocity of the pelvis frame origin and angular velocity, world axes."""
        inv_pos, inv_orn = self._pb.invertTransform(*self._base_inertial)
        pelvis, _ = self._pb.multiplyTransforms(inv_pos, inv_orn, *self._pelvis_in_root)
        return self._velocity_at(np.asarray(pelvis))

    def configuration(self) -> tuple[Vec, Vec]:
        """Simulated state as Pinocchio ``(q, v)`` (nq, nv; base twist in the base frame)."""
        base = self.root_pose()
        n = self.robot.n_joints
        q = np.concatenate([base.position_m, base.quaternion_xyzw, self.q[:n]])
        linear, angular = self._root_velocity()
        rotation = _rotation(base.quaternion_xyzw)
        v = np.concatenate([rotation.T @ linear, rotation.T @ angular, self.qd[:n]])
        return q, v

    def frame_poses(self) -> dict[str, Pose]:
        """World poses of the four limb sensor frames (sole / hand frames of the robot YAML)."""
        states = self._pb.getLinkStates(
            self.robot_id, self._sensor_links, computeForwardKinematics=True
        )
        return {limb: Pose.of(s[4], s[5]) for limb, s in zip(END_EFFECTORS, states, strict=True)}

    # ------------------------------------------------------------------ sensors

    def _limb_wrenches(self, poses: dict[str, Pose]) -> dict[str, LimbWrench]:
        points: dict[str, list[Vec]] = {limb: [] for limb in END_EFFECTORS}
        forces: dict[str, list[Vec]] = {limb: [] for limb in END_EFFECTORS}
        for contact in self._pb.getContactPoints(bodyA=self.robot_id):
            limb = self._limb_of_link.get(contact[3])
            if limb is None or contact[9] <= 0.0:
                continue
            # contact[7] is the normal on B pointing toward A (the robot): the push on the robot.
            force = (
                contact[9] * np.asarray(contact[7])
                + contact[10] * np.asarray(contact[11])
                + contact[12] * np.asarray(contact[13])
            )
            points[limb].append(np.asarray(contact[6]))
            forces[limb].append(force)
        out = {}
        for limb in END_EFFECTORS:
            pose = poses[limb]
            f_world, t_world = wrench_from_point_forces(points[limb], forces[limb], pose.position_m)
            rotation = _rotation(pose.quaternion_xyzw)
            if limb in FEET:
                contact = bool(f_world[2] > self.config.foot_contact_threshold_n)
            else:
                contact = bool(np.linalg.norm(f_world) > self.config.hand_contact_threshold_n)
            out[limb] = LimbWrench(
                rotation.T @ f_world, rotation.T @ t_world, f_world, t_world, contact
            )
        return out

    def sensors(self) -> SlaveSensors:
        """What the robot's sensors read now (see module docstring)."""
        poses = self.frame_poses()
        wrenches = self._limb_wrenches(poses)
        zmp, valid = self._zmp(poses, wrenches)
        base = self.base_pose()
        rotation = _rotation(base.quaternion_xyzw)
        _, angular = self._base_link_velocity()
        gravity = np.array([0.0, 0.0, -self.config.gravity_mps2])
        imu = ImuSample(
            base.quaternion_xyzw.copy(),
            rotation.T @ angular,
            rotation.T @ (self._base_acceleration - gravity),
        )
        return SlaveSensors(
            stamp_ns=self.t_ns,
            joint_names=self.joint_names,
            positions_rad=self.q.copy(),
            velocities_radps=self.qd.copy(),
            efforts_nm=self.tau.copy(),
            imu=imu,
            zmp_measured_m=zmp,
            zmp_measured_valid=valid,
            **wrenches,
        )

    def _zmp(self, poses: dict[str, Pose], wrenches: dict[str, LimbWrench]) -> tuple[Vec, bool]:
        origins = [poses[f].position_m for f in FEET]
        forces = [wrenches[f].force_world_n for f in FEET]
        torques = [wrenches[f].torque_world_nm for f in FEET]
        return zmp_from_wrenches(origins, forces, torques, self.config.foot_contact_threshold_n)

    # ------------------------------------------------------------------ ground truth

    def support_polygon(
        self, poses: dict[str, Pose] | None = None, wrenches: dict[str, LimbWrench] | None = None
    ) -> ConvexPolygon | None:
        """Hull (world xy) of the sole polygons of the feet in contact; ``None`` if none is."""
        poses = poses if poses is not None else self.frame_poses()
        wrenches = wrenches if wrenches is not None else self._limb_wrenches(poses)
        corners = []
        for foot in FEET:
            if wrenches[foot].in_contact:
                polygon = np.asarray(self.robot.sole_polygons_m[foot])
                local = np.column_stack([polygon, np.zeros(len(polygon))])
                rotation = _rotation(poses[foot].quaternion_xyzw)
                corners.append((local @ rotation.T + poses[foot].position_m)[:, :2])
        if not corners:
            return None
        return ConvexPolygon.from_points(np.vstack(corners))

    def ground_truth(self) -> SlaveGroundTruth:
        """Evaluation-only state (see module docstring)."""
        q, v = self.configuration()
        model, data = self.robot.model, self._pin_data
        pin.centerOfMass(model, data, q, v, False)
        base = self.base_pose()
        linear, angular = self._base_link_velocity()
        poses = self.frame_poses()
        wrenches = self._limb_wrenches(poses)
        zmp, valid = self._zmp(poses, wrenches)
        polygon = self.support_polygon(poses, wrenches)
        if polygon is None:
            vertices, margin = np.zeros((0, 2)), -math.inf
        else:
            vertices = polygon.vertices
            margin = -polygon.signed_distance(zmp[:2]) if valid else -math.inf
        reason, fall_time = self._fall
        return SlaveGroundTruth(
            stamp_ns=self.t_ns,
            base_pose=base,
            base_linear_velocity_mps=linear,
            base_angular_velocity_radps=angular,
            com_m=np.array(data.com[0]),
            com_velocity_mps=np.array(data.vcom[0]),
            support_polygon_m=np.asarray(vertices),
            zmp_margin_m=float(margin),
            torso_tilt_rad=self.tilt_rad(base),
            fallen=reason != FallReason.NONE,
            fall_reason=reason,
            fall_time_s=fall_time,
        )

    @staticmethod
    def tilt_rad(base: Pose) -> float:
        """Angle (rad) between the pelvis z axis and the world z axis."""
        z_axis = _quat_rotate(base.quaternion_xyzw, np.array([0.0, 0.0, 1.0]))
        return float(math.acos(max(-1.0, min(1.0, float(z_axis[2])))))

    def _check_fall(self) -> None:
        if self._fall[0] != FallReason.NONE:
            return
        base = self.base_pose()
        height = float(base.position_m[2])
        reason = FallReason.NONE
        if height < self.config.fall_pelvis_height_ratio * self._initial_pelvis_height_m:
            reason = FallReason.PELVIS_LOW
        elif self.tilt_rad(base) > self.config.fall_tilt_rad:
            reason = FallReason.TILT
        if reason != FallReason.NONE:
            self._fall = (reason, self.t_ns / NS_PER_S)

    @property
    def fallen(self) -> bool:
        """A fall has been detected since the last :meth:`reset` (latched)."""
        return self._fall[0] != FallReason.NONE

    @property
    def t_s(self) -> float:
        """Simulated time (s)."""
        return self.t_ns / NS_PER_S

    def object_pose(self, name: str) -> Pose:
        """World pose of scene object ``name``."""
        position, orientation = self._pb.getBasePositionAndOrientation(self.object_ids[name])
        return Pose.of(position, orientation)

    def close(self) -> None:
        """Disconnect the physics server."""
        if getattr(self, "_client", None) is not None:
            self._client.disconnect()
            self._client = None


__all__ = ["NS_PER_S", "HumanoidWorld", "WorldConfig"]
