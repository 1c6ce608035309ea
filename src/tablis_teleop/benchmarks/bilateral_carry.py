"""Benchmark: dual-arm carry through the bilateral graph (thesis 6.4, issue 8; 7 kg pallet default).

    ./bringup_scripts/teleop bench bilateral_carry [--distance-m 0.3] [--modes plain task]
        [--graph bilateral_local|bilateral_two_host] [--link interference] [--out DIR]
        [--object pallet|basket|truss] [--room-ahead] [--set NODE.PARAM=VALUE]

The graph's humanoid sim runs the ``table_carry`` scene and grasps the pallet
at ``GRASP_AT_S`` (``humanoid_sim`` ``grasp_object``: fixed constraints
between the hands and the pallet, as :mod:`sim.carry`); the virtual
operator on the master runs the ``carry`` intent
(:class:`sim.tablis.intents.CarryIntent`: reach, hold, lift, then walk
forward, 0.1 m per 2.4 s step: ``GAIT_PERIOD_S``). ``plain`` leaves the
mode alone (plain bilateral control: each slave hand follows its own master
grip); ``task`` asks ``/teleop/set_mode`` for DUAL_ARM at ``MODE_AT_S``
through ``teleop mode DUAL_ARM --at-s`` (a scheduled service call from a
separate process, :mod:`tablis_teleop.mode_request`: the mode goes through teleop_mode's rules and
/teleop/mode, as an operator's button would), so the IK keeps the hands'
relative pose and the master couples the grips. Each run is recorded and
read back (:func:`carry_metrics`): fall, drop (the hands' summed load, 0.1 s
averaged, below half the pallet's weight after the lift), hand internal force along the
hand-to-hand axis (definition and 0.1 s averaging of :mod:`sim.carry`:
mean, std, peak, growth = std of the last third / first third), the lift
and the distance the slave's feet walked while carrying, from the grasp to
the end.

In ``table_carry`` as shipped the table's front edge is 0.6 m ahead and the
grasped pallet reaches about as far, so a forward walk drives it into the
table (measured: 0.3 m asked, 0.02 m walked, the hands' load lost,
internal-force growth 47); ``--room-ahead`` moves the table 5 m ahead
(scene parameters ``table_x_m``, ``objects_x_m``) for a walking carry.

``bilateral_two_host`` needs root (network namespaces); ``teleop mode`` then
runs inside the slave host's namespace. The distance is walked at the
carry's pace (0.1 m per 2.4 s step), so 3 m is 72 s of walking: tens of
minutes of wall time on an idle 2-core machine, hours on a loaded one.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.orchestrator.graph import REPO_ROOT
from tablis_teleop.topics import (
    CLOCK,
    MASTER_VIRTUAL_OPERATOR,
    SLAVE_CLOCK,
    SLAVE_GROUND_TRUTH,
    SLAVE_SENSORS,
    TELEOP_MODE,
)

GRAVITY_MPS2 = 9.81
PALLET_KG = 7.0
#: Sim times (s) of the timeline: countdown 1.5 s, the carry intent from 3 s
#: (reach 1 s, hold 1.5 s, lift 1 s, settle 5 s, then walk); the slave's hands
#: arrive at the reach ~0.5 s after the master's, the grasp is in the hold.
COUNTDOWN_S = 1.5
INTENT_START_S = 3.0
GRASP_AT_S = 5.0
MODE_AT_S = 5.2
#: Slave hands behind the master's intent: 1.3-1.5 s measured here under load (lockstep
#: command timeouts), plus margin; the carry is measured from this after the lift.
TRACKING_LAG_S = 2.0
SETTLE_S = 5.0  # CarryIntent.settle_s: held up this long before the walk
#: The intent's walk (CarryIntent.walk_start_s with the defaults) on the master's
#: clock, which starts ~1.5 s after the slave's (see operator_lift_s): the walk
#: starts at ~11 s of slave time.
WALK_START_S = INTENT_START_S + 8.5
STEP_LENGTH_M = 0.1
#: Two steps (s). Slower than the graph's walk (3.2 s): carrying the pallet, a swing foot
#: lands 1.5-2 cm early (the stance leg sags under the load), the robot rolls onto the
#: stance sole's outer edge for ~0.75 s, the assist (rightly) locks the next lift and the
#: steps are missed until the COM stands at the toes (measured: fall at 24.5 s with 3.2 s;
#: 4.8 s: every step taken, touchdowns 0.8-1.4 cm early).
GAIT_PERIOD_S = 4.8
MODES = ("plain", "task")
#: The table (and what is on it) 5 m ahead: room for a walking carry (the grasp places
#: the pallet between the hands wherever it was).
ROOM_AHEAD = ('humanoid_sim.scene_parameters=["table_x_m=5.0", "objects_x_m=4.9"]',)
TELEOP = REPO_ROOT / "bringup_scripts" / "teleop"


def object_mass_kg(name: str) -> float:
    """Mass of a carried object of the ``table_carry`` scene (kg)."""
    from sim.scene import load_scene

    masses = {o.name: o.mass_kg for o in load_scene("table_carry").objects if o.role == "carry"}
    if name not in masses:
        raise ValueError(f"no carried object {name!r} in table_carry (known: {sorted(masses)})")
    return float(masses[name])


def carry_sets(
    walk_steps: int = 1, grasp_object: str = "pallet", gait_period_s: float = GAIT_PERIOD_S
) -> list[str]:
    """``--set`` overrides of the carry run on bilateral_local / bilateral_two_host."""
    sets = [
        "humanoid_sim.scene=table_carry", f"humanoid_sim.grasp_object={grasp_object}",
        f"humanoid_sim.grasp_at_s={GRASP_AT_S}",
        f"operator_tracker.tracker.countdown_s={COUNTDOWN_S}",
        "tablis_sim.intent=carry", "tablis_sim.intent_repeat=false",
        f"tablis_sim.intent_start_s={INTENT_START_S}", f"tablis_sim.walk_steps={walk_steps}",
        f"tablis_sim.step_length_m={STEP_LENGTH_M}", f"tablis_sim.gait_period_s={gait_period_s:g}",
        # The held load in the stabilizer's balance (its module docstring): without it the
        # pallet's moment tips the body forward onto the toes and the walk falls.
        "slave_stabilizer.stabilizer.hand_load_compensation=true",
        # The held object rides with the robot's torso, not the operator's: when the assist
        # holds the COM back (a step not taken) the hands stay with it (no high-pass fade),
        # else the pallet reaches ahead of the feet (measured: 0.47 m ahead of the COM).
        "balance_assist.balance.limbs_follow_com_highpass_hz=0.0",
    ]  # fmt: skip
    return [a for s in sets for a in ("--set", s)]


def steps_for(distance_m: float) -> int:
    """Walk steps of the carry intent to walk ``distance_m`` (at least one)."""
    return max(1, math.ceil(distance_m / STEP_LENGTH_M))


def duration_for(distance_m: float, gait_period_s: float = GAIT_PERIOD_S) -> float:
    """Sim time (s) of a run walking ``distance_m`` (0: lift and hold, end before the walk)."""
    if distance_m <= 0.0:
        return WALK_START_S  # (+ ~1.5 s to readiness): about when the slave's walk starts
    return WALK_START_S + 0.5 * steps_for(distance_m) * gait_period_s + 2.0


# ---------------------------------------------------------------------- analysis


def operator_lift_s(bag: Path) -> tuple[float, float] | None:
    """(start, end) sim time of the virtual operator's lift (its intended left-grip height).

    The master's intent clock starts when tablis_sim first hears the slave clock
    (~1.5 s of slave time here, depending on start-up), so the lift is found in the
    recorded /master/virtual_operator instead of assumed: after the reach's lowest
    point, from the first rise of more than 2 mm above it to within 1 mm of the top.
    """
    from tablis_teleop.analysis.bags import read_topics

    rows = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.intent_pose[0].position.z)
            for _h, _t, _l, m in read_topics(bag, (MASTER_VIRTUAL_OPERATOR,))]  # fmt: skip
    if len(rows) < 10:
        return None
    t, z = np.asarray(sorted(rows)).T
    bottom = int(np.argmin(z))  # the end of the reach down (the hold)
    t, z = t[bottom:], z[bottom:]
    top = float(np.max(z))
    if top - z[0] < 0.01:
        return None
    return float(t[np.argmax(z > z[0] + 0.002)]), float(t[np.argmax(z > top - 0.001)])


def mode_series(bag: Path) -> list[tuple[float, bool]]:
    """(stamp s, dual_arm) of every recorded /teleop/mode message."""
    from tablis_teleop.analysis.bags import read_topics

    out = []
    for _host, _topic, _t, msg in read_topics(bag, (TELEOP_MODE,)):
        out.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, bool(msg.dual_arm)))
    return out


def carry_metrics(
    bag: Path, grasp_at_s: float = GRASP_AT_S, mass_kg: float = PALLET_KG,
    until_walk: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """What :func:`main` prints, from a recorded carry run (see module docstring).

    Internal force and hand load from the /slave/sensors hand wrenches (which
    include the grasp constraint forces), resampled on the 2 ms control grid
    from ``TRACKING_LAG_S`` after the operator's lift (:func:`operator_lift_s`)
    to the end of the recording (``until_walk``: to the start of the intent's
    walk on the master, ``SETTLE_S`` after the lift); hand
    positions from the slave's FK. Fall, distance and mode are over the whole
    recording. Times are sim times (lockstep stamps).
    """
    from sim.carry import LOWPASS_S, CarryResult
    from tablis_teleop.analysis.metrics import attach_motion, falls_metrics
    from tablis_teleop.analysis.recording import load_recording
    from tablis_teleop.analysis.signals import resample
    from tablis_teleop.core.kinematics.robot_model import load_robot

    lift = operator_lift_s(bag)
    if lift is None:
        raise ValueError(f"{bag}: no lift of the virtual operator in /master/virtual_operator")
    lift_end_s = lift[1] + TRACKING_LAG_S
    end_s = lift[1] + SETTLE_S if until_walk else None  # the slave walks later still
    rec = load_recording(bag)
    attach_motion(rec, load_robot(rec.robot))
    if rec.motion is None:
        raise ValueError(f"{bag}: no slave FK ({rec.motion_reason})")
    falls = falls_metrics(rec)
    t0 = rec.t0_s
    ts = rec.col(SLAVE_SENSORS, "t_s") + t0
    tm = rec.motion.t_s + t0
    frames = rec.motion.frames_m
    last_s = float(min(ts[-1], tm[-1]))
    grid = np.arange(lift_end_s, min(end_s or last_s, last_s), 0.002)
    if len(grid) < 300:
        raise ValueError(
            f"{bag}: the run ends at {last_s:.2f} s, before the carry (> {lift_end_s} s)"
        )
    p_l, p_r = resample(tm, frames["left_hand"], grid), resample(tm, frames["right_hand"], grid)
    # Sensors read the object's push on each hand; the hands push the object with minus that.
    f_l = -resample(ts, rec.col(SLAVE_SENSORS, "left_hand_force_n"), grid)
    f_r = -resample(ts, rec.col(SLAVE_SENSORS, "right_hand_force_n"), grid)
    u = (p_r - p_l) / np.linalg.norm(p_r - p_l, axis=1, keepdims=True)
    vector = 0.5 * (f_r - f_l)
    load = f_l[:, 2] + f_r[:, 2]
    weight = mass_kg * GRAVITY_MPS2
    window = max(1, round(LOWPASS_S / 0.002))  # the solver's per-step chatter averaged out
    load_lowpass = np.convolve(load, np.ones(window) / window, mode="valid")
    dropped = bool(np.any(load_lowpass < 0.5 * weight))
    result = CarryResult(
        mode="", fallen=bool(falls.get("fallen")), dropped=dropped, t_s=grid,
        internal_force_n=(vector * u).sum(axis=1), internal_vector_n=vector, hand_load_n=load,
        touching=np.zeros(len(grid), dtype=bool),
    )  # fmt: skip
    lowpassed = result.internal_lowpass_n
    n = len(lowpassed) // 3
    thirds = (lowpassed[:n], lowpassed[-n:])
    mid = lambda x, t: resample(tm, x, np.array([t]))[0]  # noqa: E731
    hands_z = 0.5 * (frames["left_hand"][:, 2] + frames["right_hand"][:, 2])
    feet_x = 0.5 * (frames["left_foot"][:, 0] + frames["right_foot"][:, 0])
    # How far the pelvis moved horizontally from where it was at the grasp (a lean or a walk).
    tg = rec.col(SLAVE_GROUND_TRUTH, "t_s") + t0
    base_xy = rec.col(SLAVE_GROUND_TRUTH, "base_pose")[:, :2]
    held = (tg >= grasp_at_s) & (tg <= grid[-1])
    shift = np.linalg.norm(base_xy[held] - resample(tg, base_xy, np.array([grasp_at_s]))[0], axis=1)
    modes = mode_series(bag)
    on = [t for t, d in modes if d]
    return {
        "fallen": result.fallen, "dropped": dropped, "end_s": last_s,
        "operator_lift_s": lift, "carry_from_s": lift_end_s,
        "load_mean_n": float(np.mean(load)), "weight_n": weight,
        "internal_mean_n": result.internal_mean_n, "internal_std_n": result.internal_std_n,
        "internal_peak_n": result.internal_peak_n, "growth": result.growth,
        "std_first_third_n": float(np.std(thirds[0])),
        "std_last_third_n": float(np.std(thirds[-1])),
        "lift_m": float(mid(hands_z, lift_end_s) - mid(hands_z, lift[0])),
        "walked_m": float(mid(feet_x, last_s) - mid(feet_x, grasp_at_s)),
        "hand_spread_change_m": float(np.ptp(np.linalg.norm(p_r - p_l, axis=1))),
        "base_shift_m": float(shift.max()) if shift.size else 0.0,
        "dual_arm_on_s": on[0] if on else None, "dual_arm_at_end": bool(modes and modes[-1][1]),
    }  # fmt: skip


# ---------------------------------------------------------------------- runs


def _env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", NO_COLOR="1")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def _slave_netns(run_proc: subprocess.Popen, timeout_s: float) -> str | None:
    """The slave host's namespace of a two-host ``teleop run`` (None: not up in time).

    The orchestrator names its run ``<pid % 100000>`` (``orchestrator.run``) and the
    namespaces after it (``netns.netns_name``); ``bringup_scripts/teleop`` execs it.
    """
    from tablis_teleop.orchestrator.netns import list_namespaces, netns_name

    name = netns_name(str(run_proc.pid % 100000), "slave")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and run_proc.poll() is None:
        if name in list_namespaces():
            return name
        time.sleep(1.0)
    return None


def run_carry_graph(mode: str, graph: str, out: Path, distance_m: float, link: str | None,
                    domain_id: int, timeout_s: float = 7200.0,
                    extra_sets: tuple[str, ...] = (),
                    grasp_object: str = "pallet",
                    gait_period_s: float = GAIT_PERIOD_S) -> dict[str, Any]:  # fmt: skip
    """One recorded carry run of ``mode`` (plain / task): :func:`carry_metrics` plus run info."""
    bag = out / f"bag-{graph}-{grasp_object}-{mode}"
    duration = duration_for(distance_m, gait_period_s)
    cmd = [str(TELEOP), "run", "--graph", graph, "--duration", f"{duration:g}", "--record",
           str(bag), "--domain-id", str(domain_id), "--readiness-timeout", "300",
           *carry_sets(steps_for(distance_m) if distance_m > 0 else 1, grasp_object, gait_period_s),
           *(a for x in extra_sets for a in ("--set", x))]  # fmt: skip
    if link:
        cmd += ["--link", link]
    wall = time.monotonic()
    log = (out / f"{graph}-{mode}.log").open("w")
    run = subprocess.Popen(cmd, env=_env(domain_id), stdout=log, stderr=subprocess.STDOUT,
                           stdin=subprocess.DEVNULL)  # fmt: skip
    requester = None
    if mode == "task":
        prefix: list[str] = []
        env = _env(domain_id)
        clock = CLOCK
        if graph.endswith("two_host"):
            clock = SLAVE_CLOCK  # the graph's hosts.slave.clock_topic
            name = _slave_netns(run, 300.0)
            prefix = ["ip", "netns", "exec", name] if name else []
            # As the orchestrator sets its nodes inside the namespaces (run._base_env): the
            # service is on the slave host, reached on that host only.
            env.update(
                ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", FASTDDS_BUILTIN_TRANSPORTS="UDPv4"
            )
        requester = subprocess.Popen(
            [*prefix, str(TELEOP), "mode", "DUAL_ARM", "--at-s", str(MODE_AT_S),
             "--timeout-s", str(timeout_s), "--clock-topic", clock],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            stdin=subprocess.DEVNULL,
        )  # fmt: skip
    code = run.wait(timeout=timeout_s)
    log.close()
    answer = ""
    if requester is not None:
        if requester.poll() is None:
            requester.terminate()
        answer = (requester.communicate(timeout=30)[0] or "").strip().splitlines()
        answer = answer[-1] if answer else ""
    result: dict[str, Any] = {"mode": mode, "object": grasp_object, "exit": code,
                              "wall_s": time.monotonic() - wall, "set_mode": answer,
                              "bag": str(bag)}  # fmt: skip
    try:
        result.update(carry_metrics(bag, mass_kg=object_mass_kg(grasp_object)))
    except (ValueError, OSError) as exc:
        result["error"] = str(exc)
    return result


def format_row(graph: str, link: str | None, r: dict[str, Any]) -> str:
    """One table line."""
    # exit != 0: the orchestrator stopped the run early (e.g. its wall-time limit, 60 s per
    # sim s, on a loaded machine); the bag up to there is still measured.
    head = f"{graph:18s} {link or '-':12s} {r['object']:6s} {r['mode']:5s} {r['exit']:4d}"
    if "error" in r:
        return f"{head} {r['error']}"
    on = "-" if r["dual_arm_on_s"] is None else f"{r['dual_arm_on_s']:.2f}"
    values = (r["load_mean_n"], r["internal_mean_n"], r["internal_std_n"], r["internal_peak_n"],
              r["growth"], 100 * r["lift_m"], r["walked_m"], r["end_s"], r["wall_s"])  # fmt: skip
    return (f"{head} {'FALL' if r['fallen'] else 'no':4s} {'DROP' if r['dropped'] else 'no':4s} "
            f"{on:>7s} " + " ".join(f"{v:7.2f}" for v in values))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Run the carries and print the table."""
    argv = list(argv if argv is not None else sys.argv[1:])
    p = argparse.ArgumentParser(prog="teleop bench bilateral_carry",
                                description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("--distance-m", type=float, default=0.3, help="walk while carrying (m)")
    p.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    p.add_argument("--graph", action="append", dest="graphs",
                   help="bilateral_local (default) and/or bilateral_two_host (root)")  # fmt: skip
    p.add_argument("--link", default="interference", help="link profile of bilateral_two_host")
    p.add_argument("--out", type=Path, help="run directory (default runs/bilateral_carry-<time>)")
    p.add_argument("--object", default="pallet", choices=("pallet", "basket", "truss"),
                   help="what to grasp: 7 kg pallet, 2.5 kg basket, 6.5 kg truss")  # fmt: skip
    p.add_argument("--room-ahead", action="store_true",
                   help="move the table 5 m ahead (a walking carry; ROOM_AHEAD)")  # fmt: skip
    p.add_argument("--gait-period-s", type=float, default=GAIT_PERIOD_S,
                   help="the carry walk's gait period, two steps (s)")  # fmt: skip
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="extra teleop run --set for every run (repeatable)")  # fmt: skip
    a = p.parse_args(argv)
    graphs = a.graphs or ["bilateral_local"]
    out = a.out or REPO_ROOT / "runs" / time.strftime("bilateral_carry-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    columns = ("dual on", "load N", "mean N", "std N", "peak N", "growth", "lift cm", "walk m",
               "end s", "wall s")  # fmt: skip
    header = f"{'graph':18s} {'link':12s} {'object':6s} {'mode':5s} exit fall drop " + " ".join(
        f"{c:>7s}" for c in columns)  # fmt: skip
    rows = []
    for k, graph in enumerate(graphs):
        link = a.link if graph.endswith("two_host") else None
        for j, mode in enumerate(a.modes):
            domain = 1 + (os.getpid() + 7 * k + j) % 100
            extra = (*(ROOM_AHEAD if a.room_ahead else ()), *a.set)
            r = run_carry_graph(mode, graph, out, a.distance_m, link, domain, extra_sets=extra,
                                grasp_object=a.object, gait_period_s=a.gait_period_s)  # fmt: skip
            rows.append(format_row(graph, link, r))
            print(rows[-1], f"({r['set_mode']})" if r["set_mode"] else "", flush=True)
    print(header)
    print("\n".join(rows))
    print(f"(internal force ½ (F_R − F_L)·u, > 0 pulls apart, std/peak of its 0.1 s average, from "
          f"{TRACKING_LAG_S:g} s after the operator's lift to the end; runs in {out})")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
