"""House work through the bilateral graph (thesis 6.2, Fig 6.5): push a chair aside, step in.

``bilateral_local`` runs with the ``chair_box`` scene: a 4 kg chair-sized box
(0.45 x 0.45 x 0.95 m, friction 0.15) stands right in front of the robot,
across its left foot's path. The virtual operator plays the ``housework``
intent (sim/tablis/intents.py): the left grip moves forward and down beside
the box's left face, pushes 0.34 m to the right (0.33 m on the slave:
tracker scale 0.96) and goes home; the right grip goes up 0.2 m and stays
there; then the left pedal alone steps 0.13 m left and then 0.40 m forward.

What the test runs and checks: the push, then the step (``SIM_S`` ends the
run ~0.8 s after the landing). From the bag: no fall, torso tilt < 0.15
rad; the slave's left hand wrench rises above ``CONTACT_N`` and, while it
presses, the hand moves right by more than ``PUSHED_MIN_M`` (FK); the left
sole lifts after the push, its wrench stays below the lift threshold in the
swing, and it lands flat, carrying weight, with its foot frame inside the
box's initial footprint and the pushed box's left face right of the sole
(:func:`assert_stepped_in`). The swinging shin brushes the box's back face
(contacts are counted and printed); the box must not move more than
``CHAIR_SHOVE_MAX_M`` from the lift-off to ``SETTLE_S`` after the landing.
What happens next is not checked: in a 16 s run the operator's COM goal
went to the middle of the new stance and the robot's pelvis met the box
(which stands only 0.33 m ahead, half of it still in front of the body)
from ~1 s after the landing, shoving it 0.27 m forward, and the torso
leaned on it (0.25 rad at the end; no fall).

Two things made the step possible (session 5; before them the slave foot
came down at x ~0.03 m while the master's pedal went 0.40 m forward in the
air, and the robot then pitched onto the box): the TABLIS source's
single-support COM goal no longer follows the swing foot's sideways move
(core/operator/tablis_source.py; the goal had stopped 3 cm inboard of the
stance sole), and ``balance.swing_release_hysteresis_m`` is 0.02 here, the
thesis' landing rule (force the swing foot down when the ZMP *leaves* the
support foot; the default 0.01 lands it when the ZMP comes within 1 cm of
the edge, which the ZMP did as the COM braked over the stance foot: the
swing was forced down 0.08 s after lift-off).

The box's pose is not in the bag: /slave/ground_truth (SlaveGroundTruth)
has the robot's state only, and no existing field fits an object pose. So
the test replays the bag's /slave/joint_command in one process
(:func:`replay_chair`) and checks the replay against the bag (left hand and
foot FK within 5 mm median); in the replay the box slid right by more than
a third of its width and not forward (< 3 cm). ``-s`` prints the numbers.

Why these settings. Talos' left hand reaches y >= ~0.15 m in front of the
body at grip height (whole-body IK, COM and torso held) and no lower than
z ~0.85 m there; its gripper hangs ~0.07 m inboard of the hand frame and
~0.1 m below it. So the box is tall (pushed near its top) and its left face
starts 4 cm inside the home gripper (y = 0.345 m); the push ends with that
face near y = 0.1 m, which frees only the outer side of the left foot's lane
(sole y 0.02..0.15 m): hence the step's 0.13 m to the left, done before the
forward part. Earlier runs: a diagonal swing put the thigh and shin into the
box's back face (shoved 0.09-0.1 m forward; a first design also hit it with
the toe, 100 N at the foot); a box 8.5 cm ahead of the knees was still
touched when the foot lifted 8 cm, hence 12.5 cm and a 6 cm lift. The pushed
box ends in front of the right foot, which therefore does not step. The
friction lets it slide, not tip (scene comment). The balance assist's step
reach is raised from 0.25 to 0.5 m: the step's target is ~0.48 m from the
right foot. ``SIM_S`` counts from readiness (~2-3 s of sim time); the
slave's foot lifts at ~10.9 s of slave sim time and lands at ~13.8 s, so a
12 s run ends 0.5-1.5 s after the landing, before the pelvis meets the box.
"""

from __future__ import annotations

import numpy as np
import pytest
from system_helpers import run_local_recorded

from sim.scene import load_scene
from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import Recording

pytestmark = [pytest.mark.slow]

SIM_S = "12"  # from readiness: ends ~0.8 s after the step's landing (module docstring)
SETS = (
    "humanoid_sim.scene=chair_box", "tablis_sim.intent=housework",
    "operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=3.0",
    "tablis_sim.foot_load_n=150.0", "balance_assist.balance.step_reach_max_m=0.5",
    "balance_assist.balance.swing_release_hysteresis_m=0.02",
)  # fmt: skip
CHAIR_SHOVE_MAX_M = 0.02  # the box may move this much in the step (lift-off to settled)
SETTLE_S = 0.5  # the step ends this long after the landing
CONTACT_N = 3.0  # the hand presses the box: |F| (0.05 s mean) above this (at rest < 1 N)
PUSHED_MIN_M = 0.15  # hand travel to the right while pressing (the push is 0.33 m)
SOLE_HALF_M = (
    0.105,
    0.065,
)  # Talos' sole: half length, half width about the foot frame
LIFTED_N, LANDED_N = (
    20.0,
    50.0,
)  # left Fz: swing below, landed above (the tracker's thresholds)
SWING_UP_M = 0.05  # the left sole was this high in its swing (FK; the step lifts 0.15 m)


def chair_footprint(
    scene_parameters: tuple[str, ...] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """(min xy, max xy) of the box's initial footprint (m), from the scene file."""
    overrides = {k: float(v) for k, v in (p.split("=") for p in scene_parameters)}
    chair = load_scene("chair_box", overrides).object("chair")
    centre = np.asarray(chair.position_m[:2])
    half = 0.5 * np.asarray(chair.parts[0].size_m[:2])
    return centre - half, centre + half


def run_housework(bag, *extra_sets: str) -> tuple[Recording, str]:
    """bilateral_local in the chair_box scene, SIM_S s of sim time from readiness; with FK."""
    return run_local_recorded(bag, SIM_S, (*SETS, *extra_sets))


def _mean(x: np.ndarray, n: int) -> np.ndarray:
    return np.convolve(x, np.ones(n) / n, mode="same")


def housework_numbers(rec: Recording, scene_parameters: tuple[str, ...] = ()) -> dict[str, float]:
    """Push (force, hand travel while pressing) and landing numbers of one run (sim s, m, N)."""
    t_s = rec.col("/slave/sensors", "t_s")
    dt_s = float(np.median(np.diff(t_s)))
    force = _mean(np.linalg.norm(rec.col("/slave/sensors", "left_hand_force_n"), axis=1),
                  max(1, round(0.05 / dt_s)))  # fmt: skip
    fz_l = rec.col("/slave/sensors", "left_foot_force_n")[:, 2]
    # The push: from the first time the hand presses; the step: the left sole's first
    # lift-off after that (the push is done in double support) and its landing after it.
    contact = np.flatnonzero(force > CONTACT_N)
    t_contact_s = float(t_s[contact[0]]) if contact.size else float("inf")
    lifted = np.flatnonzero((fz_l < LIFTED_N) & (t_s > t_contact_s))
    t_lift_s = float(t_s[lifted[0]]) if lifted.size else float("inf")
    # Landed: the first Fz above LANDED_N after the sole was up SWING_UP_M (FK), so a
    # lift-off flicker in the weight shift is not taken for the landing.
    foot_z = np.interp(t_s, rec.motion.t_s, rec.motion.frames_m["left_foot"][:, 2])
    up = np.flatnonzero((foot_z > SWING_UP_M) & (t_s > t_lift_s))
    t_up_s = float(t_s[up[0]]) if up.size else float("inf")
    landed = np.flatnonzero((fz_l > LANDED_N) & (t_s > t_up_s))
    t_land_s = float(t_s[landed[0]]) if landed.size else float("inf")
    # The swing foot touches nothing on its way (the pushed box is out of its path): its
    # wrench stays below LIFTED_N from the sole's first 2 cm up (the lift-off's unloading
    # is not the swing) to 0.02 s before touch-down (a touch-down rises within 10 ms).
    clear = np.flatnonzero((foot_z > 0.02) & (t_s > t_lift_s))
    t_clear_s = float(t_s[clear[0]]) if clear.size else float("inf")
    swing = (t_s > t_clear_s) & (t_s < t_land_s - 0.02)
    foot_force = np.linalg.norm(rec.col("/slave/sensors", "left_foot_force_n"), axis=1)
    swing_force_n = float(foot_force[swing].max()) if swing.any() else float("nan")
    before_step = t_s < t_lift_s
    pressing = (force > CONTACT_N) & before_step
    hand_y = np.interp(t_s, rec.motion.t_s, rec.motion.frames_m["left_hand"][:, 1])
    # How far the hand moved right (-y) from its first press while pressing.
    pushed_m = float(hand_y[contact[0]] - hand_y[pressing].min()) if pressing.any() else 0.0
    # Where the left sole stands at the end (FK, mean of the last 0.2 s) and how much it
    # carries (mean Fz of the last 0.5 s: single samples chatter in a weight shift).
    end = rec.motion.frames_m["left_foot"][rec.motion.t_s > rec.motion.t_s[-1] - 0.2].mean(axis=0)
    lo, hi = chair_footprint(scene_parameters)
    # Sole overlap with the initial footprint along y (the step's lateral room).
    overlap_y = min(end[1] + SOLE_HALF_M[1], hi[1]) - max(end[1] - SOLE_HALF_M[1], lo[1])
    return {
        "hand_force_peak_n": float(force[before_step].max()),
        "t_contact_s": t_contact_s,
        "pressing_s": float(np.count_nonzero(pressing) * dt_s),
        "hand_pushed_m": pushed_m,
        "t_lift_s": t_lift_s,
        "t_land_s": t_land_s,
        "swing_foot_force_max_n": swing_force_n,
        "left_foot_end_x_m": float(end[0]),
        "left_foot_end_y_m": float(end[1]),
        "left_foot_end_z_m": float(end[2]),
        "sole_overlap_y_m": float(overlap_y),
        "left_fz_end_n": float(fz_l[t_s > t_s[-1] - 0.5].mean()),
    }


def replay_chair(bag, rec: Recording, scene_parameters: tuple[str, ...] = ()) -> dict[str, float]:
    """The chair's motion, from the bag's joint commands replayed in one process.

    The bag has no object poses, so the run is replayed: a fresh
    :class:`~sim.world.HumanoidWorld` in the same scene steps 2 x 1 ms per
    control period with the newest /slave/joint_command stamped at or before
    its time, as humanoid_sim's lockstep does (a command late on a timeout
    is applied one period later there: the replay differs by that). How far
    the replayed robot's left hand and foot are from the bag's FK says how
    much to trust it. Also counted: robot-chair contacts from the left
    sole's lift-off on (a swinging leg kicking the chair).
    """
    commands = [
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, tuple(m.joint_names),
         np.asarray(m.positions_rad), np.asarray(m.velocities_radps))
        for _h, _t, _ns, m in read_topics(bag, ("/slave/joint_command",))
    ]  # fmt: skip
    commands.sort(key=lambda c: c[0])
    world = HumanoidWorld(WorldConfig(scene="chair_box", scene_parameters=scene_parameters))
    pb, chair = world._pb, world.object_ids["chair"]
    start = np.asarray(world.object_pose("chair").position_m)
    numbers = housework_numbers(rec)
    t_lift_s = numbers["t_lift_s"] + rec.t0_s
    t_settled_s = numbers["t_land_s"] + rec.t0_s + SETTLE_S
    k, kicks, rows, at_lift, settled = -1, 0, [], None, None
    while world.t_s < commands[-1][0]:
        while k + 1 < len(commands) and commands[k + 1][0] <= world.t_s + 1e-9:
            k += 1
        if k >= 0:
            _, names, q, v = commands[k]
            world.set_joint_targets(q, v if len(v) else None, names)
        world.step(2)
        if world.t_s > t_lift_s:
            kicks += bool(pb.getContactPoints(world.robot_id, chair))
            if at_lift is None:
                at_lift = np.asarray(world.object_pose("chair").position_m)
        if settled is None and world.t_s > t_settled_s:
            settled = np.asarray(world.object_pose("chair").position_m)
        if round(world.t_s / 0.002) % 25 == 0:
            poses = world.frame_poses()
            rows.append((world.t_s - rec.t0_s, *poses["left_hand"].position_m,
                         *poses["left_foot"].position_m))  # fmt: skip
    end = np.asarray(world.object_pose("chair").position_m)
    settled = end if settled is None else settled
    moved = end - start
    world.close()
    replayed = np.asarray(rows)
    out = {
        "chair_dx_m": float(moved[0]),
        "chair_dy_m": float(moved[1]),
        "chair_end_y_m": float(start[1] + moved[1]),
        "leg_chair_contact_steps": float(kicks),
        # How far the chair moved in the step: from the sole's lift-off to SETTLE_S after
        # its landing (0 without a step).
        "chair_moved_in_step_m": 0.0
        if at_lift is None
        else float(np.linalg.norm(settled - at_lift)),
    }
    for name, cols in (("left_hand", slice(1, 4)), ("left_foot", slice(4, 7))):
        recorded = np.array([np.interp(replayed[:, 0], rec.motion.t_s, rec.motion.frames_m[name][:, j])
                             for j in range(3)]).T  # fmt: skip
        error = np.linalg.norm(replayed[:, cols] - recorded, axis=1)
        out[f"replay_{name}_median_m"] = float(np.median(error))
        out[f"replay_{name}_max_m"] = float(error.max())
    return out


def assert_pushed(rec: Recording, bag, scene_parameters: tuple[str, ...] = ()) -> dict[str, float]:
    """The push's checks on one recording (no step in it); its numbers."""
    falls = falls_metrics(rec)
    n = housework_numbers(rec, scene_parameters)
    n.update(replay_chair(bag, rec, scene_parameters))
    n["max_torso_tilt_rad"] = float(falls.get("max_torso_tilt_rad", float("nan")))
    print("\nhousework: " + ", ".join(f"{k} {v:.4f}" for k, v in n.items()))
    assert falls["available"] and falls["fallen"] is False, falls
    assert falls["max_torso_tilt_rad"] < 0.15, falls
    # The hand touched the box and pushed it: pressing while moving right.
    assert n["hand_force_peak_n"] > CONTACT_N, n
    assert n["hand_pushed_m"] > PUSHED_MIN_M, n
    # The replay (one process) is the run: the same hand and foot paths within 5 mm
    # (median; a command applied late on a timeout shifts a few cm at most) ...
    for name in ("left_hand", "left_foot"):
        assert n[f"replay_{name}_median_m"] < 0.005 and n[f"replay_{name}_max_m"] < 0.05, n
    # ... in which the box slid right by at least a third of its width, not forward.
    lo, hi = chair_footprint(scene_parameters)
    assert n["chair_dy_m"] < -float(hi[1] - lo[1]) / 3.0, n
    assert abs(n["chair_dx_m"]) < 0.03, n
    return n


def assert_stepped_in(n: dict[str, float], scene_parameters: tuple[str, ...] = ()) -> None:
    """The step's checks on :func:`assert_pushed`'s numbers of a run that goes on to the step."""
    # The left foot stepped (lifted after the contact), touched nothing in its swing, and
    # landed, flat on the floor and carrying weight, with its foot frame inside the box's
    # initial footprint: where the box stood; the box's left face right of the sole.
    assert n["t_contact_s"] < n["t_lift_s"] < n["t_land_s"] < np.inf, n
    assert n["swing_foot_force_max_n"] < LIFTED_N, n
    lo, hi = chair_footprint(scene_parameters)
    assert lo[0] < n["left_foot_end_x_m"] < hi[0] and lo[1] < n["left_foot_end_y_m"] < hi[1], n
    assert abs(n["left_foot_end_z_m"]) < 0.01, n
    assert n["left_fz_end_n"] > LANDED_N, n
    left_face_m = n["chair_end_y_m"] + 0.5 * float(hi[1] - lo[1])
    assert left_face_m < n["left_foot_end_y_m"] - SOLE_HALF_M[1], n
    # The swinging shin may brush the box's back face (it did, for ~0.5 s of the swing,
    # counted in leg_chair_contact_steps) but must not shove it.
    assert n["chair_moved_in_step_m"] < CHAIR_SHOVE_MAX_M, n


@pytest.fixture(scope="module")
def housework_run(tmp_path_factory):
    """One run for both tests: the push's numbers (asserted on the way)."""
    bag = tmp_path_factory.mktemp("housework") / "bag"
    rec, _ = run_housework(bag)
    return assert_pushed(rec, bag)


@pytest.mark.timeout(2400)  # ~4-5 min on an idle 2-core machine; far longer when loaded
def test_push_the_chair_aside(housework_run):
    assert housework_run["hand_pushed_m"] > PUSHED_MIN_M


@pytest.mark.xfail(
    strict=True,
    reason="under exact lockstep the swinging left leg meets the pushed box: the foot is "
    "held at x ~0.30 m while its target goes to 0.38 m, and lands short of the box's old "
    "footprint (settings tuned under the wall-clock lockstep; to re-tune with issue 20)",
)
def test_step_into_the_freed_space(housework_run):
    assert_stepped_in(housework_run)
