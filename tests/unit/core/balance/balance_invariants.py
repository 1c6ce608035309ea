"""Invariant checks of BalanceAssist runs, recomputed from the outputs (not trusting the state).

Tolerance: the extended DCM, CCM and COM must be inside the PSR by their
margins up to ``TOL_M`` = 1e-9 m (the limiter puts them exactly on the margin
hull; the rest is rounding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, BalanceStateData
from tablis_teleop.core.balance.lipm import zmp_from_com
from tablis_teleop.core.balance.support_region import ConvexPolygon, foot_safe_rect
from tablis_teleop.core.types import FootMode, WholeBodyTargets

TOL_M = 1e-9


@dataclass
class Run:
    outputs: list[WholeBodyTargets] = field(default_factory=list)
    states: list[BalanceStateData] = field(default_factory=list)
    dts: list[float] = field(default_factory=list)


def run_stream(
    assist: BalanceAssist,
    samples,
    dt_s: float = 0.002,
    feed_zmp: bool = True,
    measured_noise_m: float | None = None,
    dt_jitter: float = 0.0,
    seed: int = 0,
    t0: float = 0.0,
) -> Run:
    """Kinematic plant (robot COM = assisted COM), optional measured ZMP noise and dt jitter."""
    rng = np.random.default_rng(seed)
    run = Run()
    previous: tuple[np.ndarray, np.ndarray] | None = None  # (COM, velocity) of the last output
    zmp_ref = None
    t = t0
    for targets in samples:
        dt = dt_s * (1.0 + dt_jitter * rng.uniform(-1.0, 1.0))
        t += dt
        measured = None
        if measured_noise_m is not None and zmp_ref is not None:
            measured = zmp_ref + rng.normal(0.0, measured_noise_m, 2)
        output, state = assist.step(t, dt, targets, zmp_ref if feed_zmp else None, measured)
        p = output.com.position_m[:2].copy()
        if previous is not None:
            v = (p - previous[0]) / dt  # backward differences, valid for a varying dt
            zmp_ref = zmp_from_com(p, (v - previous[1]) / dt, state.omega_radps)
            previous = (p, v)
        else:
            previous = (p, np.zeros(2))
        run.outputs.append(output)
        run.states.append(state)
        run.dts.append(dt)
    return run


def foot_yaw(q_xyzw) -> float:
    """Heading of a foot: yaw of its x axis projected on the floor (tested against scipy)."""
    x, y, z, w = (float(v) for v in q_xyzw)
    return math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


def lowest_corner_z(q_xyzw, position_z: float, corners: list[tuple[float, float]]) -> float:
    """Lowest world z of the sole corners (third row of the rotation matrix)."""
    x, y, z, w = (float(v) for v in q_xyzw)
    r20, r21 = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x)
    return float(position_z) + min(r20 * cx + r21 * cy for cx, cy in corners)


def psr_from_output(
    config: BalanceConfig, output: WholeBodyTargets, extra_m: float = 0.0
) -> ConvexPolygon:
    """PSR rebuilt independently (scipy hull) from the assisted foot poses."""
    insets = (
        config.safe_inset_front_m,
        config.safe_inset_back_m,
        config.safe_inset_inner_m,
        config.safe_inset_outer_m,
    )
    points = []
    for is_left, pose in ((False, output.right_foot), (True, output.left_foot)):
        rect = foot_safe_rect(config.right_sole, is_left, *insets, extra_m)
        yaw = foot_yaw(pose.quaternion_xyzw)
        c, s = math.cos(yaw), math.sin(yaw)
        for x, y in rect.corners():
            points.append((pose.position_m[0] + c * x - s * y, pose.position_m[1] + s * x + c * y))
    pts = np.array(points)
    return ConvexPolygon(pts[ConvexHull(pts).vertices])


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def check_run(
    config: BalanceConfig,
    run: Run,
    rebuild_every: int = 10,
    landing_speed_mps: float | None = None,
) -> dict[str, int]:
    """Assert every invariant at every cycle after the first; returns a few statistics.

    Recomputed from the outputs: COM velocity (backward difference), omega
    from the output COM height, T_d from the output foot heights, the PSR
    (every ``rebuild_every`` cycles, with scipy). ``landing_speed_mps`` is the
    V_f_max in use (default: the config's normal one).
    """
    v_f = config.max_landing_speed_mps if landing_speed_mps is None else landing_speed_mps
    stats = {"cycles": len(run.states), "limited": 0, "swing": 0, "locked": 0}
    corners = [(x, y) for x, y in config.right_sole.corners().tolist()]
    for k, (out, st) in enumerate(zip(run.outputs, run.states, strict=True)):
        poses = (out.com, out.head, out.left_hand, out.right_hand, out.left_foot, out.right_foot)
        for pose in poses:
            p, q = pose.position_m.tolist(), pose.quaternion_xyzw.tolist()
            assert _finite(p) and _finite(q), (k, p, q)
            assert abs(math.sqrt(sum(c * c for c in q)) - 1.0) < 1e-9
        for value in (st.extended_dcm_xy, st.ccm_xy, st.dcm_xy, st.com_m, st.zmp_ref_xy):
            assert _finite(value.tolist())
        stats["limited"] += st.com_limited
        stats["swing"] += FootMode.SWING in st.foot_modes
        stats["locked"] += FootMode.LOCKED_FOR_LANDING in st.foot_modes
        # Feet: no sole corner below the floor; at most one foot off the floor.
        feet = (out.right_foot, out.left_foot)
        heights = []
        for side, pose in enumerate(feet):
            floor = st.floor_height_m[side]
            lowest = lowest_corner_z(pose.quaternion_xyzw, pose.position_m[2], corners)
            assert lowest >= floor - 1e-12, (k, side, lowest)
            heights.append(float(pose.position_m[2]) - floor)
        assert sum(h > config.contact_height_m for h in heights) <= 1, (k, heights)
        if k == 0:
            continue
        prev_out, prev_st = run.outputs[k - 1], run.states[k - 1]
        dt = run.dts[k]
        px, py, pz = out.com.position_m.tolist()
        qx, qy, _ = prev_out.com.position_m.tolist()
        vx, vy = (px - qx) / dt, (py - qy) / dt
        omega = math.sqrt(
            config.gravity_mps2 / max(config.com_height_min_m, pz - min(st.floor_height_m))
        )
        landing_delay = max(0.0, *heights) / v_f
        assert abs(omega - st.omega_radps) <= 1e-12 * omega, k
        assert abs(landing_delay - st.landing_delay_s) <= 1e-12, k
        reach = 1.0 / omega + landing_delay
        ext = (px + vx * reach, py + vy * reach)
        ccm = (px - vx / omega, py - vy / omega)
        assert abs(ext[0] - st.extended_dcm_xy[0]) + abs(ext[1] - st.extended_dcm_xy[1]) < 1e-9
        assert abs(ccm[0] - st.ccm_xy[0]) + abs(ccm[1] - st.ccm_xy[1]) < 1e-9
        psr = ConvexPolygon(st.psr_polygon_xy)
        if st.limit_mode == "dcm_ccm_lpf":
            d_ext, d_ccm, d_com = (psr.signed_distance(x) for x in (ext, ccm, (px, py)))
            assert d_ext <= -config.dcm_margin_m + TOL_M, (k, d_ext)
            assert d_ccm <= -config.ccm_margin_m + TOL_M, (k, d_ccm)
            assert d_com <= -config.com_margin_m + TOL_M, (k, d_com)
        if rebuild_every and k % rebuild_every == 0:
            rebuilt = psr_from_output(config, out)
            assert abs(rebuilt.area_m2 - psr.area_m2) < 1e-9, k
            for vertex in psr.vertex_list:
                assert abs(rebuilt.signed_distance(vertex)) < 1e-9, k
        for side, pose in enumerate(feet):
            prev_pose = (prev_out.right_foot, prev_out.left_foot)[side]
            # A foot held for landing never rises.
            if st.foot_modes[side] == FootMode.LOCKED_FOR_LANDING:
                assert pose.position_m[2] <= prev_pose.position_m[2] + 1e-12, (k, side)
            # A foot in contact in both cycles keeps its XY and yaw.
            if st.foot_in_contact[side] and prev_st.foot_in_contact[side]:
                dxy = pose.position_m[:2] - prev_pose.position_m[:2]
                assert abs(dxy[0]) + abs(dxy[1]) <= 1e-12, (k, side)
                yaw, prev_yaw = foot_yaw(pose.quaternion_xyzw), foot_yaw(prev_pose.quaternion_xyzw)
                assert abs(math.remainder(yaw - prev_yaw, 2 * math.pi)) < 1e-9, (k, side)
    return stats
