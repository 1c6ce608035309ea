"""The rigid two-handed grasp: an object tied to both hand links by fixed constraints.

The carry experiment (:mod:`sim.carry`) and the ``humanoid_sim`` node
(``grasp_object``) grasp the same way: the object is placed between the hands
(its base ``GRASP_DROP_M`` below their midpoint), its collisions with the robot
are switched off, and each hand link is tied to it by a PyBullet
``JOINT_FIXED`` constraint at their current relative pose (no finger model).
A module of its own so that the sim node does not import the experiment's
operator and IK stack.
"""

from __future__ import annotations

import numpy as np
import pybullet

from sim.world import HumanoidWorld

GRASP_DROP_M = 0.03


def grasp_between_hands(world: HumanoidWorld, object_name: str, max_force_n: float) -> list[int]:
    """Place the object between the hands and tie each hand link to it (fixed constraints).

    Shared by :func:`sim.carry.run_carry` and the ``humanoid_sim`` node (``grasp_object``). Returns
    the (left, right) constraint ids, for :func:`grasp_forces_n`.
    """
    pb = world._pb
    body = world.object_ids[object_name]
    hands = [world._frame_links["left_hand"], world._frame_links["right_hand"]]
    links = pb.getLinkStates(world.robot_id, hands, computeForwardKinematics=True)
    frames = world.frame_poses()
    middle = 0.5 * (frames["left_hand"].position_m + frames["right_hand"].position_m)
    base = middle + np.array([0.0, 0.0, -GRASP_DROP_M])
    pb.resetBasePositionAndOrientation(body, base.tolist(), [0.0, 0.0, 0.0, 1.0])
    pb.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    for link in range(-1, pb.getNumJoints(world.robot_id)):
        pb.setCollisionFilterPair(world.robot_id, body, link, -1, 0)
    inv_pos, inv_orn = pb.invertTransform(base.tolist(), [0.0, 0.0, 0.0, 1.0])
    constraints = []
    for link, state in zip(hands, links, strict=True):
        # Link COM frame (PyBullet's constraint parent frame) expressed in the object frame.
        child_pos, child_orn = pb.multiplyTransforms(inv_pos, inv_orn, state[0], state[1])
        cid = pb.createConstraint(
            world.robot_id, link, body, -1, pybullet.JOINT_FIXED, [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0], child_pos, [0.0, 0.0, 0.0, 1.0], child_orn,
        )  # fmt: skip
        pb.changeConstraint(cid, maxForce=max_force_n)
        constraints.append(cid)
    return constraints


def grasp_forces_n(world: HumanoidWorld, constraints: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) force (N, world axes) each grasp constraint applies to its hand.

    ``getConstraintState`` gives the force on the constraint's parent (the hand):
    the push of the object on the hand, what an ideal wrist F/T sensor reads (the
    hand pushes the object with the opposite force).
    """
    left, right = (np.asarray(world._pb.getConstraintState(cid)[:3]) for cid in constraints)
    return left, right
