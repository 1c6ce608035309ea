"""Visual meshes in link frames: the link pose times the mesh pose is Pinocchio's mesh pose."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.view.link_poses import LinkPoseSolver
from tablis_teleop.core.view.meshes import load_visuals, mesh_parts


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def test_each_mesh_sits_where_pinocchio_places_it(talos):
    visuals = load_visuals(talos.model, talos.urdf_path, talos.package_dir)
    parts = mesh_parts(talos.model, visuals)
    assert len(parts) > 40 and all(p.mesh_path.is_file() for p in parts)
    rng = np.random.default_rng(0)
    q = talos.random_configuration(rng)
    solver = LinkPoseSolver(talos.model, talos.q_initial)
    poses = solver.poses(talos.joint_names, q[7:], q[:3], q[3:7])
    data, geometry_data = talos.model.createData(), visuals.createData()
    pin.forwardKinematics(talos.model, data, q)
    pin.updateGeometryPlacements(talos.model, data, visuals, geometry_data)
    by_name = {g.name: k for k, g in enumerate(visuals.geometryObjects)}
    meshes = [g for g in visuals.geometryObjects if str(g.meshPath).lower().endswith(".stl")]
    assert len(meshes) == len(parts)
    for geometry, part in zip(meshes, parts, strict=True):
        k = poses.names.index(part.link)
        world_link = pin.XYZQUATToSE3(
            np.concatenate([poses.positions_m[k], poses.quaternions_xyzw[k]])
        )
        link_mesh = pin.XYZQUATToSE3(np.concatenate([part.position_m, part.quaternion_xyzw]))
        expected = geometry_data.oMg[by_name[geometry.name]]
        assert (world_link * link_mesh).isApprox(expected, 1e-9), geometry.name
