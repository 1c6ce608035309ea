"""Bad operator input through the whole unilateral chain (issue 6, "Bad input").

One lockstep run of ``config/graphs/unilateral.yaml`` (≈ 16 s of sim time)
replays a tracker recording generated here (100 Hz: a standing operator who
sways, shifts onto the right foot and lifts the left one, hands circling)
into which every run-time fault is injected at a known time: a 0.6 s dropout
(starting while the foot is in the air), the right hand teleporting 1 m,
NaN poses, left/right swapped trackers (hands and feet crossing), and the
recorder's clock going back 2 s and jumping 3 s ahead. Each fault's window is
then checked separately in the bag: the robot never falls, every stage's
output stays finite, targets, commanded COM, hands and joints change by a
bounded amount per control cycle, the targets hold or are exactly on the
retargeted clean motion, and the tracker's status shows the case was
detected. A malformed file is a separate, fast test: an error naming the
file, line and column, and exit code 2 before any robot node starts (the
orchestrator runs the tracker's ``preflight`` hook while planning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from system_helpers import run_teleop

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.slave_motion import slave_motion
from tablis_teleop.conversions import ns_from_time
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.operator.replay import write_csv
from tablis_teleop.core.operator.sample import (
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    WAIST,
    OperatorSample,
)
from tablis_teleop.core.operator.scenarios import Keys, make_scenario
from tablis_teleop.core.operator.tracker import TrackerConfig
from tablis_teleop.core.types import ContactIntent

# The faulty run takes ~3-5 min of wall time (lockstep, RTF 0.04-0.3 on a loaded machine).
pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]

RATE_HZ = 100.0  # a VIVE-like tracker rate; the tracker node runs at 500 Hz
COUNTDOWN_S = 1.0  # shortened from the 5 s of the thesis: following from t = 1 s (+1 s blend)
RUN_S = 16.0
PERIOD_S = 0.002  # the tracker's control period (500 Hz)
STARTUP_S = 1.0  # tracker time before which a skipped period is start-up, not a fault


@dataclass(frozen=True)
class Fault:
    """A fault injected into the recording over ``[t0_s, t1_s)`` (true operator time)."""

    t0_s: float
    t1_s: float


DROPOUT = Fault(3.0, 3.6)  # no rows at all
TELEPORT = Fault(5.0, 5.3)  # right hand 1 m forward
NAN = Fault(7.0, 7.3)  # left hand position NaN (+ one NaN waist row after it)
NAN_WAIST_S = 7.8
SWAP = Fault(9.0, 10.5)  # hand rows and foot rows exchanged (tracker IDs mixed up)
CLOCK_BACK_S = 12.0  # recorder clock goes back 2 s here ...
CLOCK_AHEAD_S = 13.5  # ... and jumps 3 s ahead here
TELEPORT_M = np.array([1.0, 0.0, 0.0])


HAND_AMPLITUDE_M = 0.08
HAND_FREQUENCY_HZ = 0.4
STANDING = make_scenario(
    "standing_idle",
    {"start_s": 0.0, "hold_s": 60.0, "sway_amplitude_m": 0.02, "sway_frequency_hz": 0.3},
)
# Weight onto the right foot, the left foot lifted 6 cm over the dropout's start, back.
COM_SHIFT_Y = Keys([0.0]).move(1.4, 2.4, [-0.07]).move(3.6, 4.6, [0.0]).track()
LIFT_S = (2.5, 3.3)
LEFT_FOOT_Z = Keys([0.0]).move(LIFT_S[0], 2.9, [0.06]).move(2.9, LIFT_S[1], [0.0]).track()


def base_sample(t_s: float) -> OperatorSample:
    """The clean operator at ``t_s``: standing, swaying, lifting a foot, hands circling.

    The ``standing_idle`` posture (COM sway ±2 cm at 0.3 Hz, faded in over
    2 s), a weight shift onto the right foot while the left foot is lifted
    6 cm (the dropout starts near its highest point), and both hands moving on
    vertical ellipses in opposite phase (±8 cm, 0.4 Hz, ≈ 0.2 m/s), so every
    fault hits moving targets. Sole forces follow from the posture.
    """
    posture = STANDING.posture(t_s)
    posture.waist_m = posture.waist_m + np.array([0.0, COM_SHIFT_Y(t_s)[0], 0.0])
    posture.left_foot_m = posture.left_foot_m + np.array([0.0, 0.0, LEFT_FOOT_Z(t_s)[0]])
    s = posture.to_sample(t_s, STANDING.body)
    poses = s.poses.copy()
    w = 2.0 * math.pi * HAND_FREQUENCY_HZ * t_s
    for row, phase in ((LEFT_HAND, 0.0), (RIGHT_HAND, math.pi)):
        poses[row, 0] += HAND_AMPLITUDE_M * math.sin(w + phase)
        poses[row, 2] += 0.75 * HAND_AMPLITUDE_M * (1.0 - math.cos(w + phase))
    return OperatorSample(t_s, poses, s.left_foot_force_n, s.right_foot_force_n)


def write_faulty_recording(path: Path) -> Path:
    """The base motion sampled at RATE_HZ up to RUN_S with every fault above injected."""
    samples = []
    for k in range(round((RUN_S + 1.0) * RATE_HZ)):
        t_s = k / RATE_HZ
        s = base_sample(t_s)
        poses = s.poses.copy()
        if DROPOUT.t0_s <= t_s < DROPOUT.t1_s:
            continue
        if TELEPORT.t0_s <= t_s < TELEPORT.t1_s:
            poses[RIGHT_HAND, :3] += TELEPORT_M
        if NAN.t0_s <= t_s < NAN.t1_s:
            poses[LEFT_HAND, :3] = math.nan
        if math.isclose(t_s, NAN_WAIST_S):
            poses[WAIST] = math.nan
        if SWAP.t0_s <= t_s < SWAP.t1_s:
            poses[[LEFT_HAND, RIGHT_HAND]] = poses[[RIGHT_HAND, LEFT_HAND]]
            poses[[LEFT_FOOT, RIGHT_FOOT]] = poses[[RIGHT_FOOT, LEFT_FOOT]]
        # The recorder's clock: 2 s back at CLOCK_BACK_S, then 3 s ahead (net +1 s).
        recorded_s = t_s + (-2.0 if CLOCK_BACK_S <= t_s < CLOCK_AHEAD_S else 0.0)
        recorded_s += 1.0 if t_s >= CLOCK_AHEAD_S else 0.0
        samples.append(OperatorSample(recorded_s, poses, s.left_foot_force_n, s.right_foot_force_n))
    return write_csv(path, samples, comment="bad-input test recording (test_unilateral_bad_input)")


# --------------------------------------------------------------------------- the bag

TOPICS = (
    "/operator/targets",
    "/operator/status",
    "/slave/assisted_targets",
    "/slave/whole_body_command",
    "/slave/joint_command",
    "/slave/ground_truth",
)
TARGET_KEYS = ("com", "left_hand", "right_hand", "left_foot", "right_foot")


def _pose7(pose) -> list[float]:
    p, o = pose.position, pose.orientation
    return [p.x, p.y, p.z, o.x, o.y, o.z, o.w]


def _targets(msgs) -> dict[str, np.ndarray]:
    out = {"t": np.array([ns_from_time(m.header.stamp) * 1e-9 for m in msgs])}
    for key in TARGET_KEYS:
        out[key] = np.array([_pose7(getattr(m, key)) for m in msgs]).reshape(-1, 7)
    out["intents"] = np.array(
        [(m.left_contact_intent, m.right_contact_intent) for m in msgs]
    ).reshape(-1, 2)
    return out


def load_run(bag: Path) -> dict[str, dict[str, np.ndarray]]:
    """Arrays per topic; times are tracker time (s since the tracker's first cycle)."""
    msgs: dict[str, list] = {topic: [] for topic in TOPICS}
    for _host, topic, _log_ns, msg in read_topics(bag, TOPICS):
        msgs[topic].append(msg)
    for topic in TOPICS:
        assert msgs[topic], f"{topic}: nothing recorded"
        msgs[topic].sort(key=lambda m: ns_from_time(m.header.stamp))
    run = {
        "targets": _targets(msgs["/operator/targets"]),
        "assisted": _targets(msgs["/slave/assisted_targets"]),
    }
    # Tracker time 0 is its first cycle, before the recorder started: one cycle per
    # 2 ms control period in lockstep, so stamp - (seq - 1) * period is that origin.
    # Tracker time is stamp - first stamp, so the earliest origin is time 0. Under
    # load the start can skip periods once (CI: 46 periods between the first two
    # recorded cycles, the sim stepping on its command timeout before the chain ran);
    # from STARTUP_S on — before the first fault — no period may be skipped or repeated.
    seqs = np.array([m.seq for m in msgs["/operator/targets"]])
    origins_s = run["targets"]["t"] - (seqs - 1) * PERIOD_S
    t0_s = float(origins_s[0])
    settled = run["targets"]["t"] - t0_s > STARTUP_S
    assert settled.any() and np.ptp(origins_s[settled]) < 1e-6, (
        "the tracker skipped or repeated control periods after start-up"
    )
    for name in ("targets", "assisted"):
        run[name]["t"] = run[name]["t"] - t0_s
    robot = load_robot("talos")
    commands = msgs["/slave/whole_body_command"]
    t = np.array([ns_from_time(m.header.stamp) * 1e-9 for m in commands]) - t0_s
    joints = np.array([m.positions_rad for m in commands])
    base = np.array([_pose7(m.base_pose) for m in commands])
    motion = slave_motion(robot, t, base, list(commands[0].joint_names), joints)
    run["command"] = {
        "t": t,
        "joints": joints,
        "base": base,
        "com": np.array([[m.com_ref.x, m.com_ref.y, m.com_ref.z] for m in commands]),
        "left_hand": motion.frames_m["left_hand"],
        "right_hand": motion.frames_m["right_hand"],
        "left_foot": motion.frames_m["left_foot"],
    }
    final = msgs["/slave/joint_command"]
    run["joint_command"] = {
        "t": np.array([ns_from_time(m.header.stamp) * 1e-9 for m in final]) - t0_s,
        "joints": np.array([m.positions_rad for m in final]),
    }
    truth = msgs["/slave/ground_truth"]
    run["truth"] = {
        "t": np.array([ns_from_time(m.header.stamp) * 1e-9 for m in truth]) - t0_s,
        "pelvis_z": np.array([m.base_pose.position.z for m in truth]),
        "fallen": np.array([m.fallen for m in truth]),
    }
    status = [
        (
            ns_from_time(m.header.stamp) * 1e-9 - t0_s,
            {kv.key: kv.value for kv in m.status[0].values},
        )
        for m in msgs["/operator/status"]
    ]
    run["status"] = {
        "t": np.array([s[0] for s in status]),
        **{key: np.array([s[1][key] for s in status]) for key in status[0][1]},
    }
    return run


def window(d: dict[str, np.ndarray], t0_s: float, t1_s: float) -> np.ndarray:
    """Boolean mask of ``d["t"]`` within ``[t0_s, t1_s]``."""
    return (d["t"] >= t0_s) & (d["t"] <= t1_s)


def max_step_m(positions: np.ndarray) -> float:
    """Largest change of a position between consecutive cycles (m)."""
    return float(np.linalg.norm(np.diff(positions[:, :3], axis=0), axis=1).max())


def status_at(run, key: str, t0_s: float, t1_s: float) -> np.ndarray:
    """The tracker status ``key`` over ``[t0_s, t1_s]``."""
    return run["status"][key][window(run["status"], t0_s, t1_s)]


# Per control cycle (2 ms) of a moving operator (≈ 0.25 m/s, sampled at 100 Hz, so
# its targets step every 5th cycle): a few mm. A glitch let through would be 0.1-1 m.
TARGET_STEP_LIMIT_M = 0.005
COMMAND_HAND_STEP_LIMIT_M = 0.005
COMMAND_COM_STEP_LIMIT_M = 0.001
JOINT_STEP_LIMIT_RAD = 0.02  # 10 rad/s; this motion needs < 0.01
FOLLOW_TOLERANCE_M = 0.003  # one 100 Hz sample of hand motion (exact otherwise)
SCALE = TrackerConfig().scale  # the default the run uses (0.96)


def expected_targets(run, key: str, row: int, t_s: np.ndarray) -> np.ndarray:
    """Where the clean operator puts target ``key`` at tracker times ``t_s`` (retargeted).

    The replay hands the tracker the last recorded sample at or before t;
    the retargeting offset is fitted on the clean, fully synced stretch 2-2.9 s.
    """
    sample_t = np.floor(t_s * RATE_HZ + 1e-6) / RATE_HZ
    op = np.array([base_sample(float(t)).poses[row, :3] for t in sample_t])
    clean = window(run["targets"], 2.0, 2.9)
    t_clean = run["targets"]["t"][clean]
    op_clean = np.array(
        [base_sample(float(t)).poses[row, :3] for t in np.floor(t_clean * RATE_HZ + 1e-6) / RATE_HZ]
    )
    offset = np.median(run["targets"][key][clean, :3] - SCALE * op_clean, axis=0)
    return SCALE * op + offset


@pytest.fixture(scope="module")
def faulty_run(tmp_path_factory):
    """One recorded lockstep run of the unilateral graph replaying the faulty recording."""
    tmp = tmp_path_factory.mktemp("bad_input")
    recording = write_faulty_recording(tmp / "faulty_operator.csv")
    bag = tmp / "bag"
    result = run_teleop(
        "run", "--graph", "unilateral", "--duration", str(RUN_S), "--record", str(bag),
        "--set", "operator_tracker.source=replay",
        "--set", f"operator_tracker.replay_file={recording}",
        "--set", f"operator_tracker.tracker.countdown_s={COUNTDOWN_S}",
        timeout_s=1700,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr
    assert "s of sim time reached" in result.stdout
    run = load_run(bag)
    run["stdout"] = result.stdout
    return run


def test_robot_never_falls_and_every_stage_stays_finite_and_smooth(faulty_run):
    run = faulty_run
    assert run["targets"]["t"][-1] > 15.0, "the run did not cover every fault"
    truth = run["truth"]
    assert not truth["fallen"].any(), "SlaveGroundTruth reports a fall"
    standing_z = truth["pelvis_z"][0]
    assert np.abs(truth["pelvis_z"] - standing_z).max() < 0.05  # no sagging either
    for stage in ("targets", "assisted"):
        for key in TARGET_KEYS:
            assert np.isfinite(run[stage][key]).all(), f"{stage} {key}: non-finite"
    for stage in ("command", "joint_command"):
        assert np.isfinite(run[stage]["joints"]).all(), f"{stage}: non-finite joints"
    assert np.isfinite(run["command"]["base"]).all()
    # Bounded per-cycle change over the whole run, faults included.
    for key in TARGET_KEYS:
        assert max_step_m(run["targets"][key]) < TARGET_STEP_LIMIT_M, key
        assert max_step_m(run["assisted"][key]) < TARGET_STEP_LIMIT_M, key
    for hand in ("left_hand", "right_hand"):
        assert max_step_m(run["command"][hand]) < COMMAND_HAND_STEP_LIMIT_M, hand
    assert max_step_m(run["command"]["com"]) < COMMAND_COM_STEP_LIMIT_M
    for stage in ("command", "joint_command"):  # IK output and the stabilizer's final command
        following = run[stage]["t"] >= 0.0
        steps = np.abs(np.diff(run[stage]["joints"][following], axis=0))
        assert steps.max() < JOINT_STEP_LIMIT_RAD, stage
    # The tracker synced after the shortened countdown and ended following.
    assert "sync" in set(run["status"]["phase"])
    assert set(status_at(run, "phase", 2.0, 16.0)) == {"sync"}


def test_dropout_holds_with_both_feet_landed_then_resumes(faulty_run):
    run = faulty_run
    tg = run["targets"]
    # No frame for 0.6 s: after input_timeout_s (0.1 s) the tracker reports a dropout ...
    assert set(status_at(run, "dropout", DROPOUT.t0_s + 0.15, DROPOUT.t1_s - 0.05)) == {"true"}
    assert set(status_at(run, "dropout", DROPOUT.t0_s - 0.8, DROPOUT.t0_s - 0.05)) == {"false"}
    assert set(status_at(run, "dropout", DROPOUT.t1_s + 0.05, DROPOUT.t1_s + 1.0)) == {"false"}
    # ... holds every target still, the lifted left foot in the air, but with both
    # feet's intent LANDED (the operator's intent is unknown) ...
    lifted = window(tg, DROPOUT.t0_s - 0.2, DROPOUT.t0_s - 0.02)
    assert (tg["intents"][lifted, 0] == ContactIntent.LIFTED).all()
    held = window(tg, DROPOUT.t0_s + 0.12, DROPOUT.t1_s - 0.01)
    for key in TARGET_KEYS:
        assert np.ptp(tg[key][held, :3], axis=0).max() < 1e-9, key
    assert (tg["intents"][held] == ContactIntent.LANDED).all()
    held_foot_z_m = tg["left_foot"][held, 2][0]
    assert held_foot_z_m > 0.04
    # ... so the assist lands the foot (on the floor before input returns), and the
    # robot's commanded foot follows it down and stays there while the blend back
    # from the held pose brings the operator's foot target down too.
    assisted, cmd = run["assisted"], run["command"]
    landed = window(assisted, DROPOUT.t1_s - 0.05, DROPOUT.t1_s + 1.5)
    assert assisted["left_foot"][landed, 2].max() < 0.01
    standing_z_m = cmd["left_foot"][window(cmd, 1.0, 1.2), 2].mean()
    cmd_landed = window(cmd, DROPOUT.t1_s, DROPOUT.t1_s + 1.5)
    assert np.abs(cmd["left_foot"][cmd_landed, 2] - standing_z_m).max() < 0.015
    # ... and is back on the operator within the 1 s blend.
    later = window(tg, DROPOUT.t1_s + 1.1, DROPOUT.t1_s + 1.3)
    for key, row in (("left_hand", LEFT_HAND), ("right_hand", RIGHT_HAND), ("com", WAIST)):
        error = np.linalg.norm(
            tg[key][later, :3] - expected_targets(run, key, row, tg["t"][later]), axis=1
        )
        assert error.max() < FOLLOW_TOLERANCE_M, key


def test_teleporting_hand_is_rejected_and_never_reaches_the_robot(faulty_run):
    run = faulty_run
    tg = run["targets"]
    before = int(status_at(run, "rejected_teleport", 0.0, TELEPORT.t0_s - 0.01)[-1])
    after = int(status_at(run, "rejected_teleport", TELEPORT.t1_s + 0.1, 16.0)[0])
    assert before == 0
    assert after == round((TELEPORT.t1_s - TELEPORT.t0_s) * RATE_HZ)  # every glitched row
    assert int(run["status"]["rejected_teleport"][-1]) == after  # and nothing else
    assert set(status_at(run, "dropout", TELEPORT.t0_s + 0.15, TELEPORT.t1_s - 0.05)) == {"true"}
    near = window(tg, TELEPORT.t0_s - 0.5, TELEPORT.t1_s + 1.5)
    expected = expected_targets(run, "right_hand", RIGHT_HAND, tg["t"][near])
    # Held, then blended back (a few cm behind the moving hand), never dragged
    # towards the glitch 1 m ahead.
    assert np.linalg.norm(tg["right_hand"][near, :3] - expected, axis=1).max() < 0.1
    back = window(tg, TELEPORT.t1_s + 1.05, TELEPORT.t1_s + 1.5)
    error = tg["right_hand"][back, :3] - expected_targets(
        run, "right_hand", RIGHT_HAND, tg["t"][back]
    )
    assert np.linalg.norm(error, axis=1).max() < FOLLOW_TOLERANCE_M
    # The commanded hand (FK of the IK output) stays within its clean range ahead.
    cmd = run["command"]
    clean_x_m = cmd["right_hand"][window(cmd, 2.0, TELEPORT.t0_s), 0].max()
    glitch_x_m = cmd["right_hand"][window(cmd, TELEPORT.t0_s, TELEPORT.t1_s + 1.5), 0].max()
    assert glitch_x_m < clean_x_m + 0.02


def test_nan_poses_are_rejected_and_never_reach_the_robot(faulty_run):
    run = faulty_run
    before = int(status_at(run, "rejected_invalid", 0.0, NAN.t0_s - 0.01)[-1])
    after = int(status_at(run, "rejected_invalid", NAN_WAIST_S + 0.1, 16.0)[0])
    assert before == 0
    assert after == round((NAN.t1_s - NAN.t0_s) * RATE_HZ) + 1  # the hand rows + one waist row
    assert int(run["status"]["rejected_invalid"][-1]) == after
    assert set(status_at(run, "dropout", NAN.t0_s + 0.15, NAN.t1_s - 0.05)) == {"true"}
    # The single NaN waist row is dropped without a dropout (the next row is 10 ms later).
    assert set(status_at(run, "dropout", NAN_WAIST_S - 0.1, NAN_WAIST_S + 0.3)) == {"false"}
    tg = run["targets"]
    back = window(tg, NAN.t1_s + 1.05, NAN.t1_s + 1.6)
    for key, row in (("left_hand", LEFT_HAND), ("com", WAIST)):
        expected = expected_targets(run, key, row, tg["t"][back])
        assert np.linalg.norm(tg[key][back, :3] - expected, axis=1).max() < FOLLOW_TOLERANCE_M


def test_swapped_left_right_trackers_are_swapped_back(faulty_run):
    run = faulty_run
    inside = (SWAP.t0_s + 0.05, SWAP.t1_s - 0.05)
    assert set(status_at(run, "hands_swapped", *inside)) == {"true"}
    assert set(status_at(run, "feet_swapped", *inside)) == {"true"}
    for key in ("hands_swapped", "feet_swapped"):
        assert set(status_at(run, key, SWAP.t1_s + 0.05, 16.0)) == {"false"}
        assert set(status_at(run, key, 0.0, SWAP.t0_s - 0.05)) == {"false"}
    tg = run["targets"]
    near = window(tg, SWAP.t0_s - 0.3, SWAP.t1_s + 0.3)
    assert set(status_at(run, "dropout", SWAP.t0_s - 0.3, SWAP.t1_s + 0.3)) == {"false"}
    # The robot never sees the crossing: every target stays on the right side and on track.
    for key, row in (("left_hand", LEFT_HAND), ("right_hand", RIGHT_HAND),
                     ("left_foot", LEFT_FOOT), ("right_foot", RIGHT_FOOT)):  # fmt: skip
        error = np.linalg.norm(
            tg[key][near, :3] - expected_targets(run, key, row, tg["t"][near]), axis=1
        )
        assert error.max() < FOLLOW_TOLERANCE_M, key
    assert (tg["left_foot"][near, 1] > tg["right_foot"][near, 1] + 0.1).all()
    assert (tg["left_hand"][near, 1] > tg["right_hand"][near, 1] + 0.2).all()


def test_clock_jumps_in_the_file_are_retimed_and_followed_through(faulty_run):
    run = faulty_run
    assert "2 clock jumps re-timed (line" in run["stdout"]  # the tracker's start log line
    assert all("2 clock jumps re-timed" in s for s in run["status"]["source"])
    span = (CLOCK_BACK_S - 0.5, CLOCK_AHEAD_S + 1.5)
    assert set(status_at(run, "dropout", *span)) == {"false"}
    tg = run["targets"]
    near = window(tg, *span)
    for key, row in (("left_hand", LEFT_HAND), ("right_hand", RIGHT_HAND), ("com", WAIST)):
        error = np.linalg.norm(
            tg[key][near, :3] - expected_targets(run, key, row, tg["t"][near]), axis=1
        )
        assert error.max() < FOLLOW_TOLERANCE_M, key


# --------------------------------------------------------------------------- malformed file

BAD_LINE = 12  # comment line 1, header line 2, data row k on line k + 3


def write_malformed_recording(path: Path) -> Path:
    """A clean 2 s recording whose data row 9 (line 12) has a non-number waist height."""
    write_csv(path, [base_sample(k / RATE_HZ) for k in range(200)], comment="malformed")
    lines = path.read_text().splitlines()
    fields = lines[BAD_LINE - 1].split(",")
    fields[10] = "1.05x"  # t_s, 7 head columns, waist_x, waist_y, waist_z
    lines[BAD_LINE - 1] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def malformed_run(tmp_path_factory):
    """``teleop run`` of the unilateral graph with a malformed replay file: (path, result)."""
    path = write_malformed_recording(tmp_path_factory.mktemp("malformed") / "malformed.csv")
    result = run_teleop(
        "run", "--graph", "unilateral", "--duration", "5",
        "--set", "operator_tracker.source=replay",
        "--set", f"operator_tracker.replay_file={path}",
        timeout_s=240,
    )  # fmt: skip
    return path, result


@pytest.mark.timeout(300)
def test_malformed_replay_file_fails_the_run_naming_file_line_and_column(malformed_run):
    path, result = malformed_run
    output = result.stdout + result.stderr
    assert result.returncode != 0, output[-3000:]
    assert f"{path}: line {BAD_LINE}, column waist_z='1.05x': not a number" in output
    assert "ready in" not in output and "s of sim time reached" not in output
    assert "phase countdown" not in output  # no operator target was ever produced


@pytest.mark.timeout(300)
def test_malformed_replay_file_exits_2_before_any_robot_node_starts(malformed_run):
    path, result = malformed_run
    assert result.returncode == 2, result.stdout[-3000:] + result.stderr
    assert f"{path}: line {BAD_LINE}, column waist_z" in result.stderr
    for robot_node in ("humanoid_sim", "slave_stabilizer", "ik_smoother", "balance_assist"):
        assert f"[{robot_node}]" not in result.stdout, robot_node
