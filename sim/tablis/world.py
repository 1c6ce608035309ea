"""TABLIS in PyBullet (DIRECT): fixed base, torque control, operator wrenches at grips and pedals.

:class:`TablisWorld` loads the generated URDF (inertia from the file, no
collision geometry: the cockpit only touches its operator, whose forces come
in as wrenches) and steps it at ``dt_s`` (1 kHz default):

* the joint torque sent to the bodies is the command clipped to the URDF
  effort limit (the motor drivers saturate) minus joint friction
  ``F_c·sat(v / v_ε) + b·v``; ``v_ε`` is chosen per joint so the explicit
  friction stays stable at this step for that joint's inertia (1 kHz:
  mm/s-level creep instead of true stiction);
* the armature (reflected rotor inertia, Tab 4.7) is added to the child
  link's inertia about the joint axis: PyBullet has no armature, and a
  rotor spinning with the joint adds exactly that diagonal term (its small
  coupling into parallel parent axes is the approximation);
* PyBullet's default link damping and velocity motors are off;
* wrenches given per end effector (world axes, at the frame origin) are
  applied for one step, as an operator's hands and feet would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pybullet
from numpy.typing import NDArray

from sim.tablis.model import TablisModel
from tablis_teleop.core.config import param
from tablis_teleop.core.types import LIMBS

Vec = NDArray[np.float64]

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class WorldConfig:
    """Physics settings of the TABLIS world."""

    dt_s: float = param(0.001, "physics step (s)", lo=1e-4, hi=0.01)
    gravity_mps2: float = param(9.81, "gravity (m/s^2, along -z)", lo=0.0, hi=20.0)
    friction: bool = param(True, "joint Coulomb and viscous friction")
    armature: bool = param(True, "reflected rotor inertia on each joint")
    friction_velocity_min_radps: float = param(
        0.01, "smallest friction smoothing velocity (rad/s)", lo=1e-4, hi=1.0
    )
    solver_iterations: int = param(50, "PyBullet solver iterations", lo=1, hi=500)


@dataclass(frozen=True, eq=False)
class EndEffectorState:
    """One grip or pedal frame in the world: position, rotation, twist."""

    position_m: Vec
    quaternion_xyzw: Vec
    rotation: Vec
    linear_mps: Vec
    angular_radps: Vec


class TablisWorld:
    """The exoskeleton in its own PyBullet DIRECT client (see module docstring)."""

    def __init__(
        self, tablis: TablisModel, config: WorldConfig = WorldConfig(), q0_rad: Vec | None = None
    ) -> None:
        self.tablis = tablis
        self.config = config
        self.client = pybullet.connect(pybullet.DIRECT)
        c = self.client
        pybullet.setTimeStep(config.dt_s, physicsClientId=c)
        pybullet.setGravity(0.0, 0.0, -config.gravity_mps2, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            numSolverIterations=config.solver_iterations, physicsClientId=c
        )
        self.body = pybullet.loadURDF(
            str(tablis.urdf_path),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        by_name, link_by_name = {}, {}
        for j in range(pybullet.getNumJoints(self.body, physicsClientId=c)):
            info = pybullet.getJointInfo(self.body, j, physicsClientId=c)
            by_name[info[1].decode()] = j
            link_by_name[info[12].decode()] = j
        self.joint_indices = [by_name[name] for name in tablis.joint_names]
        self.ee_links = [link_by_name[frame] for frame in tablis.ee_frames]
        for link in range(-1, pybullet.getNumJoints(self.body, physicsClientId=c)):
            pybullet.changeDynamics(
                self.body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=c,
            )
        if config.armature:
            self._add_armature()
        # Velocity motors off: every joint is driven by TORQUE_CONTROL alone.
        pybullet.setJointMotorControlArray(
            self.body,
            self.joint_indices,
            pybullet.VELOCITY_CONTROL,
            forces=[0.0] * len(self.joint_indices),
            physicsClientId=c,
        )
        self.tau_peak_nm = tablis.master.tau_limit_nm.copy()
        self.coulomb_nm = tablis.coulomb_friction_nm if config.friction else np.zeros(27)
        self.viscous_nms = tablis.viscous_friction_nms if config.friction else np.zeros(27)
        self.friction_velocity_radps = self._friction_velocities()
        self.t_s = 0.0
        self.steps = 0
        self.applied_tau_nm = np.zeros(len(self.joint_indices))
        self.reset(tablis.master.q_home_rad if q0_rad is None else q0_rad)

    def _add_armature(self) -> None:
        c = self.client
        for j, kind, armature in zip(
            self.joint_indices, self.tablis.joint_kinds, self.tablis.armature_kgm2, strict=True
        ):
            info = pybullet.getDynamicsInfo(self.body, j, physicsClientId=c)
            inertia = list(info[2])
            inertia[_AXIS_INDEX[self.tablis.description.joints[kind].axis]] += float(armature)
            pybullet.changeDynamics(self.body, j, localInertiaDiagonal=inertia, physicsClientId=c)

    def _friction_velocities(self) -> Vec:
        """v_ε per joint: explicit friction of slope F_c/v_ε stays stable at dt (margin 2)."""
        model = self.tablis.master.model
        data = model.createData()
        m_inv = np.diag(np.linalg.inv(pin.crba(model, data, self.tablis.master.q_home_rad)))
        v_eps = 2.0 * self.config.dt_s * self.coulomb_nm * np.abs(m_inv)
        return np.maximum(v_eps, self.config.friction_velocity_min_radps)

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client >= 0:
            pybullet.disconnect(physicsClientId=self.client)
            self.client = -1

    def reset(self, q_rad: Vec, v_radps: Vec | None = None) -> None:
        """Set the joint state (and sim time to 0)."""
        v = np.zeros(len(self.joint_indices)) if v_radps is None else v_radps
        for j, qi, vi in zip(self.joint_indices, q_rad, v, strict=True):
            pybullet.resetJointState(
                self.body, j, float(qi), float(vi), physicsClientId=self.client
            )
        self.t_s = 0.0
        self.steps = 0
        self._read()

    def _read(self) -> None:
        states = pybullet.getJointStates(self.body, self.joint_indices, physicsClientId=self.client)
        self.q_rad = np.array([s[0] for s in states])
        self.v_radps = np.array([s[1] for s in states])
        self._ee: tuple[EndEffectorState, ...] | None = None

    def end_effectors(self) -> tuple[EndEffectorState, ...]:
        """Grip and pedal frames in ``LIMBS`` order (PyBullet's own kinematics)."""
        if self._ee is None:
            self._ee = self._read_end_effectors()
        return self._ee

    def _read_end_effectors(self) -> tuple[EndEffectorState, ...]:
        links = pybullet.getLinkStates(
            self.body,
            self.ee_links,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=self.client,
        )
        out = []
        for s in links:
            quat = np.array(s[5])
            rotation = np.array(pybullet.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            out.append(
                EndEffectorState(np.array(s[4]), quat, rotation, np.array(s[6]), np.array(s[7]))
            )
        return tuple(out)

    def friction_torque(self, v_radps: Vec) -> Vec:
        """Joint friction opposing ``v_radps`` (N m)."""
        return (
            self.coulomb_nm * np.clip(v_radps / self.friction_velocity_radps, -1.0, 1.0)
            + self.viscous_nms * v_radps
        )

    def step(self, tau_command_nm: Vec, ee_wrenches: Vec | None = None) -> None:
        """Advance one step with a joint torque command and (4, 6) world wrenches at the EEs."""
        c = self.client
        tau = np.clip(np.nan_to_num(tau_command_nm), -self.tau_peak_nm, self.tau_peak_nm)
        applied = tau - self.friction_torque(self.v_radps)
        self.applied_tau_nm = tau
        pybullet.setJointMotorControlArray(
            self.body,
            self.joint_indices,
            pybullet.TORQUE_CONTROL,
            forces=applied.tolist(),
            physicsClientId=c,
        )
        if ee_wrenches is not None:
            for link, ee, wrench in zip(
                self.ee_links, self.end_effectors(), ee_wrenches, strict=True
            ):
                pybullet.applyExternalForce(
                    self.body,
                    link,
                    wrench[:3].tolist(),
                    ee.position_m.tolist(),
                    pybullet.WORLD_FRAME,
                    physicsClientId=c,
                )
                pybullet.applyExternalTorque(
                    self.body, link, wrench[3:].tolist(), pybullet.WORLD_FRAME, physicsClientId=c
                )
        pybullet.stepSimulation(physicsClientId=c)
        self.steps += 1
        self.t_s = self.steps * self.config.dt_s
        self._read()


__all__ = ["LIMBS", "EndEffectorState", "TablisWorld", "WorldConfig"]
