"""Benchmark: the unknown 0.07 m step through the bilateral graph, normal vs unknown-terrain mode.

Runs ``bilateral_local`` on the ``unknown_step`` scene (the step under the
slave's left lane only; the master's virtual floor flat until the slave's
floor-height detector reports it) for the whole traversal — the left foot up
onto the step, the left sole alone on it while the right foot swings past
its front edge, the left foot down off the far side — once per mode, one
after the other: ``normal`` (the mode off) and ``unknown_terrain``
(``balance_assist.unknown_terrain``: landing speed 0.4 -> 0.1 m/s, COM
cut-off 1.0 -> 0.4 Hz, what the UNKNOWN_TERRAIN mode sets). Prints per run:
fall, tilt, detected height, the left sole's landing speed on the step (FK,
fastest descent in the 0.2 s before touch-down), its time alone on the
step, where the feet went, and the master's floor under the left pedal.
Why each setting: ``tests/system/test_bilateral_unknown_step.py``, which
asserts the traversal on one normal run (the same settings). ``--bags DIR`` analyses
``DIR/<mode>`` from an earlier run.

Thesis 6.3, Fig 6.6-6.7. Run: ``teleop bench unknown_step [--modes ...] [--out DIR | --bags DIR]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tablis_teleop.analysis.metrics import attach_motion, falls_metrics
from tablis_teleop.analysis.recording import Recording, load_recording, run_robot
from tablis_teleop.analysis.signals import compare
from tablis_teleop.core.kinematics.robot_model import (
    load_robot_config,
    resolve_robot_yaml,
    sole_box_m,
)
from tablis_teleop.paths import TELEOP
from tablis_teleop.topics import MASTER_STATE, SLAVE_FLOOR_HEIGHTS, SLAVE_SENSORS

STEP_HEIGHT_M = 0.07
SIM_S = "18"
STEP_X_M = 0.48  # centre of the 0.5 m deep step: its front edge at x = 0.23 m
EDGE_X_M = STEP_X_M - 0.25
FAR_EDGE_X_M = STEP_X_M + 0.25
SCENE = f'["step_x_m={STEP_X_M}", "step_y_m=0.3", "step_width_m=0.6"]'
SETS = (
    "humanoid_sim.scene=unknown_step", f"humanoid_sim.scene_parameters={SCENE}",
    "operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=3.0",
    "tablis_sim.step_length_m=0.25", "tablis_sim.walk_lift_m=0.2",
    "tablis_sim.gait_period_s=6.4",
    "balance_assist.balance.step_reach_max_m=0.4",
    "balance_assist.balance.swing_release_hysteresis_m=0.02",
)  # fmt: skip
DETECTED_M = 0.03  # a latched floor above this is the step (the flat floor reads ~0)
MODES = {"normal": (), "unknown_terrain": ("balance_assist.unknown_terrain=true",)}


def step_numbers(rec: Recording) -> dict[str, float]:
    """Detection, master floor and traversal numbers of the left foot's step (sim s, m).

    Raises ValueError when the left foot's floor was never latched on the step.

    Slave and master numbers are each taken on their own clock: the master
    trails the slave by a load-dependent amount, so their stamps are not
    compared with each other.
    """
    t_fh = rec.col(SLAVE_FLOOR_HEIGHTS, "t_s")
    left_fh = rec.col(SLAVE_FLOOR_HEIGHTS, "left_floor_height_m")
    on_step = np.flatnonzero(left_fh > DETECTED_M)
    if not on_step.size:
        raise ValueError(f"left floor never above {DETECTED_M} m: max {left_fh.max():.4f} m")
    i = on_step[0]
    t_detect_s = float(t_fh[i])
    # Slave: touch-down (left Fz back above 20 N after the swing), the sole's descent
    # speed in the 0.2 s before it (FK); then the left sole alone on the step (right
    # Fz < 20 N, its floor latched on the step) and where the feet went after.
    t_s = rec.col(SLAVE_SENSORS, "t_s")
    fz_l = rec.col(SLAVE_SENSORS, "left_foot_force_n")[:, 2]
    fz_r = rec.col(SLAVE_SENSORS, "right_foot_force_n")[:, 2]
    swing = np.flatnonzero((fz_l < 20.0) & (t_s < t_detect_s))
    after = np.flatnonzero((fz_l >= 20.0) & (t_s > t_s[swing[-1]])) if swing.size else []
    t_touch_s = float(t_s[after[0]]) if len(after) else float("nan")
    tm, frames = rec.motion.t_s, rec.motion.frames_m
    z = frames["left_foot"][:, 2]
    window = (tm > t_touch_s - 0.2) & (tm <= t_touch_s)
    v = np.gradient(z, tm)
    landing_mps = float(-v[window].min()) if window.sum() > 2 else float("nan")
    floor_at_sensor = np.interp(t_s, t_fh, left_fh)
    alone = (t_s > t_detect_s) & (fz_l > 300.0) & (fz_r < 20.0) & (floor_at_sensor > DETECTED_M)
    t_alone = t_s[alone]
    mid = np.searchsorted(tm, float(np.median(t_alone))) if t_alone.size else 0
    t_end_alone = float(t_alone[-1]) if t_alone.size else float("inf")
    right_down = np.flatnonzero((t_s > t_end_alone) & (fz_r > 100.0))
    landed = np.searchsorted(tm, t_s[right_down[0]]) if right_down.size else 0
    # Master: the left pedal's last lift-off before its floor rose to the step, the floor
    # then, its highest value after. "Rose" is the step's height, not any change: on the
    # flat floor the detector latches within a few mm of 0 (runs: -1.8 to +1.8 mm), and
    # the master's floor follows that too.
    t_m = rec.col(MASTER_STATE, "t_s")
    master_left = rec.col(MASTER_STATE, "left_floor_height_m")
    contact = rec.col(MASTER_STATE, "left_foot_contact").astype(bool)
    rose = np.flatnonzero(master_left > DETECTED_M)
    t_rise_s = float(t_m[rose[0]]) if rose.size else float("inf")
    liftoffs = np.flatnonzero(contact[:-1] & ~contact[1:]) + 1
    liftoffs = liftoffs[t_m[liftoffs] < t_rise_s]
    lag = compare(t_m, rec.col(MASTER_STATE, "left_foot")[:, 2], tm, z)
    right_slave = rec.col(SLAVE_FLOOR_HEIGHTS, "right_floor_height_m")
    right_master = rec.col(MASTER_STATE, "right_floor_height_m")
    at_liftoff = float(master_left[liftoffs[-1]]) if liftoffs.size else float("nan")
    return {
        "t_detect_s": t_detect_s,
        "detected_m": float(left_fh[i]),
        "detected_last_m": float(left_fh[-1]),
        "right_max_abs_m": float(np.abs(right_slave).max()),
        "t_touch_s": t_touch_s,
        "landing_mps": landing_mps,
        "left_single_support_s": float(t_alone.size * np.median(np.diff(t_s))),
        "slave_left_x_on_step_m": float(frames["left_foot"][mid, 0]),
        "slave_left_z_on_step_m": float(z[mid]),
        "slave_right_landed": float(right_down.size > 0),
        "slave_right_x_landed_m": float(frames["right_foot"][min(landed, len(tm) - 1), 0]),
        "slave_left_x_end_m": float(frames["left_foot"][-1, 0]),
        "slave_left_z_end_m": float(z[-1]),
        "master_t_liftoff_s": float(t_m[liftoffs[-1]]) if liftoffs.size else float("nan"),
        "master_left_at_liftoff_m": at_liftoff,
        "master_t_rise_s": t_rise_s,
        "master_left_max_m": float(master_left.max()),
        "master_left_end_m": float(master_left[-1]),
        "master_right_max_abs_m": float(np.abs(right_master).max()),
        "left_foot_z_lag_s": float(lag.lag_s) if lag is not None else float("nan"),
    }  # fmt: skip


def run_mode(out: Path, extra: Sequence[str], env: dict[str, str]) -> bool:
    """``teleop run`` of the step graph for SIM_S s from readiness, recorded to ``out``."""
    args = [str(TELEOP), "run", "--graph", "bilateral_local", "--duration", SIM_S,
            "--record", str(out), "--readiness-timeout", "300"]  # fmt: skip
    for s in (*SETS, *extra):
        args += ["--set", s]
    done = subprocess.run(args, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, check=False)  # fmt: skip
    if done.returncode != 0:
        print(f"{out.name} run failed ({done.returncode}):\n{done.stdout[-3000:]}", file=sys.stderr)
    return done.returncode == 0


def load_with_motion(bag: Path) -> Recording:
    """The recording with the slave's FK (sole poses) attached."""
    from tablis_teleop.core.kinematics.robot_model import load_robot

    rec = load_recording(bag)
    attach_motion(rec, load_robot(rec.robot))
    if rec.motion is None:
        raise ValueError(f"{bag}: no slave FK ({rec.motion_reason})")
    return rec


def single_support_forces(rec: Recording) -> dict[str, float]:
    """Stance-sole Fz of the slave vs floor Fz of the master, each in its own single support (N).

    Thesis 6.2: the slave's single support carries ~1200 N while the master's
    virtual floor gives ~200 N. Slave single support: one sole under 20 N;
    master: one pedal in contact with its virtual floor.
    """
    fz_l = rec.col(SLAVE_SENSORS, "left_foot_force_n")[:, 2]
    fz_r = rec.col(SLAVE_SENSORS, "right_foot_force_n")[:, 2]
    right_alone, left_alone = (fz_l < 20.0) & (fz_r >= 20.0), (fz_r < 20.0) & (fz_l >= 20.0)
    slave = np.concatenate([fz_r[right_alone], fz_l[left_alone]])
    state = rec.series[MASTER_STATE]
    on_l = np.asarray(state["left_foot_contact"], dtype=bool)
    on_r = np.asarray(state["right_foot_contact"], dtype=bool)
    master = np.concatenate([np.asarray(state["left_floor_force_n"])[on_l & ~on_r],
                             np.asarray(state["right_floor_force_n"])[on_r & ~on_l]])  # fmt: skip
    nan = float("nan")
    return {
        "slave_median_n": float(np.median(slave)) if slave.size else nan,
        "slave_p99_n": float(np.percentile(slave, 99)) if slave.size else nan,
        "master_median_n": float(np.median(master)) if master.size else nan,
        "master_p99_n": float(np.percentile(master, 99)) if master.size else nan,
    }


COLUMNS = (("fallen", "fall"), ("max_torso_tilt_rad", "tilt rad"), ("detected_m", "detect m"),
           ("landing_mps", "land m/s"), ("left_single_support_s", "alone s"),
           ("slave_left_x_on_step_m", "L on x m"), ("slave_right_x_landed_m", "R land x"),
           ("slave_left_x_end_m", "L end x"), ("master_left_max_m", "m floor"),
           ("detected_last_m", "end floor"))  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Run (or read) one bag per mode and print the table."""
    parser = argparse.ArgumentParser(prog="teleop bench unknown_step",
                                     description=__doc__.split("\n\n")[0])  # fmt: skip
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES))
    parser.add_argument("--out", help="record the bags under this new directory")
    parser.add_argument("--bags", help="analyse DIR/<mode> instead of running")
    args = parser.parse_args(argv)
    root = Path(args.bags or args.out or tempfile.mkdtemp(prefix="unknown_step-"))
    if not args.bags:
        root.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        for mode in args.modes:
            wall = time.monotonic()
            if not run_mode(root / mode, MODES[mode], env):
                return 1
            print(f"{mode}: {SIM_S} s sim in {time.monotonic() - wall:.0f} s wall", flush=True)
    print(f"{'mode':16s}" + "".join(f"{label:>10s}" for _, label in COLUMNS))
    forces = []
    for mode in args.modes:
        rec = load_with_motion(root / mode)
        falls = falls_metrics(rec)
        try:
            numbers = step_numbers(rec)
        except ValueError as exc:  # the foot never reached the step
            print(f"{mode:16s} fallen {falls['fallen']}, {exc}")
            continue
        n = {**numbers, "fallen": float(bool(falls["fallen"])),
             "max_torso_tilt_rad": float(falls["max_torso_tilt_rad"])}  # fmt: skip
        print(f"{mode:16s}" + "".join(f"{n[key]:10.3f}" for key, _ in COLUMNS))
        forces.append((mode, single_support_forces(rec)))
    for mode, f in forces:
        print(f"{mode}: single support, slave stance sole Fz median {f['slave_median_n']:.0f} / "
              f"p99 {f['slave_p99_n']:.0f} N; master floor Fz median {f['master_median_n']:.0f} / "
              f"p99 {f['master_p99_n']:.0f} N (thesis 1200 N vs 200 N)")  # fmt: skip
    heel_m = -sole_box_m(load_robot_config(resolve_robot_yaml(run_robot(root / args.modes[0]))))[0]
    print(f"(sim s / m / m/s; x of the sole frames, heel {heel_m:g} m behind; the step spans "
          f"x {EDGE_X_M:g}-{FAR_EDGE_X_M:g} m under the left lane; bags in {root})")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
