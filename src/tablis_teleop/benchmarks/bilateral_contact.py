"""Benchmark: soft vs hard block contact through the bilateral graph, shaped vs flat feedback.

Runs ``bilateral_local`` twice side by side (own DDS domains) on the
``contact_blocks`` scene with the virtual operator's ``press`` intent: once
with the [impl] feedback shaping, once flat (all band gains 1). Per run and
hand (left: soft block, right: hard block), raw slave force and fed-back
``f_slave``: peak, contact rise rate, mid-band (1-10 Hz) rms and decay time
(:func:`~tablis_teleop.analysis.metrics.decay_time_s`). ``--bags DIR``
analyses ``DIR/shaped`` and ``DIR/flat`` from an earlier run instead.

``--set`` passes parameters to both runs, ``--serial`` runs them one after
the other, ``--runs shaped flat off`` adds a control run without force
feedback (``off``). "hold std" is the spread of |f| over the steady press
(0.5 s after the onset to 0.4 s before the release): the hard block's
contact chatter, which a 1-10 Hz band misses. Lockstep is exact: a sim
never steps without the command of its step (on a loaded machine the runs
only take longer; a stage that waits past ``lockstep.deadlock_guard_s`` ends
its run with an error).

Thesis 5.4, Fig 5.10-5.11. Run: ``teleop bench bilateral_contact [--out DIR | --bags DIR]``.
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
from typing import Any

import numpy as np

from tablis_teleop.analysis.metrics import band_energy, decay_time_s
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.paths import TELEOP
from tablis_teleop.topics import MASTER_HAPTIC_STATE, SLAVE_LIMB_WRENCHES

# Sim seconds after the graph is ready: the tracker's 1 s countdown and 0.5 s
# blend, the operator's press from 3.5 s of master time (+0.5 s rest, 0.6 s
# down, 3 s hold): the grips are back up before the end.
SIM_S = 8.0
SETS = (
    "humanoid_sim.scene=contact_blocks",
    "tablis_sim.intent=press",
    "tablis_sim.intent_repeat=false",
    "tablis_sim.intent_start_s=3.5",
    "tablis_controller.haptic_every=2",  # HapticState at 500 Hz (sim)
    "operator_tracker.tracker.countdown_s=1.0",
    "operator_tracker.tracker.blend_s=0.5",
)
FLAT = tuple(
    f"tablis_controller.controller.slave.shaping.{gain}=1.0"
    for gain in ("low_gain", "mid_gain", "high_gain")
)
RUNS = {"shaped": (), "flat": FLAT}
# The control: no force feedback at all (the master's grips are not pushed back).
OFF = ("tablis_controller.controller.slave.enabled=false",)
ALL_RUNS = {**RUNS, "off": OFF}
HANDS = {"left_hand": "soft", "right_hand": "hard"}
HOLD_S = 3.2  # analysis window from the contact onset
RELEASE_MARGIN_S = 0.4  # the grips start up ~3.0 s after the onset
RAW, FED = (SLAVE_LIMB_WRENCHES, "{}_force_n"), (MASTER_HAPTIC_STATE, "{}_f_slave_n")


def uniform(rec: Any, source: tuple[str, str], limb: str, dt_s: float = 0.002):
    """(t, force (N, 3)) of ``source`` resampled on a uniform grid (repeated stamps dropped)."""
    topic, col = source
    t, idx = np.unique(rec.col(topic, "t_s"), return_index=True)
    f = rec.col(topic, col.format(limb))[idx]
    grid = np.arange(t[0], t[-1], dt_s)
    return grid, np.stack([np.interp(grid, t, f[:, i]) for i in range(3)], axis=1)


def onset_s(rec: Any, limb: str) -> float:
    """First time the slave's hand feels its block (raw |Fz| above 2 N); ValueError if never."""
    t, f = uniform(rec, RAW, limb)
    touching = np.flatnonzero(np.abs(f[:, 2]) > 2.0)
    if not len(touching):
        raise ValueError(f"{limb} never touched its block")
    return float(t[touching[0]])


def rise_rate_nps(t: np.ndarray, f: np.ndarray, start_s: float) -> float:
    """Max slope of the 50 ms moving average of Fz in the 0.3 s after ``start_s`` (N/s).

    The moving average keeps the 25-40 Hz chatter of the slave's hands from
    passing for the contact's own rise.
    """
    k = round(0.05 / (t[1] - t[0]))
    smooth = np.convolve(f[:, 2], np.ones(k) / k, mode="same")
    window = (t >= start_s) & (t <= start_s + 0.3)
    return float(np.gradient(smooth, t)[window].max())


def contact_numbers(rec: Any, limb: str) -> dict[str, float]:
    """Onset, and per raw / fed-back force: peak, rise rate, mid-band rms, decay time."""
    start = onset_s(rec, limb)
    out: dict[str, float] = {"onset_s": start}
    for name, source in (("raw", RAW), ("fed", FED)):
        t, f = uniform(rec, source, limb)
        hold = (t >= start) & (t <= start + HOLD_S)
        out[f"{name}_peak_n"] = float(np.linalg.norm(f[hold], axis=1).max())
        out[f"{name}_rise_nps"] = rise_rate_nps(t, f, start)
        out[f"{name}_band_rms_n"] = band_energy(t[hold], f[hold])["band_rms"]
        # Decay: from the impact to before the release (the lift rings the band again).
        pressed = (t >= start) & (t <= start + HOLD_S - RELEASE_MARGIN_S)
        out[f"{name}_decay_s"] = decay_time_s(t[pressed], f[pressed])
        # The steady press, without the impact and the release: how much it chatters.
        steady = (t >= start + 0.5) & (t <= start + HOLD_S - RELEASE_MARGIN_S)
        out[f"{name}_hold_std_n"] = float(np.linalg.norm(f[steady], axis=1).std())
    return out


def run_domains(domain_id: int) -> tuple[int, int]:
    """DDS domains of the shaped and the flat run: ours, and 101 (ROS allows 0..101)."""
    return domain_id, 101 if domain_id != 101 else 100


def start_run(out: Path, extra: Sequence[str], domain_id: int, env: dict | None = None):
    """``teleop run`` of the contact graph recording to ``out`` (a Popen, stdout piped)."""
    args = [str(TELEOP), "run", "--graph", "bilateral_local", "--duration", str(SIM_S)]
    args += ["--record", str(out), "--domain-id", str(domain_id), "--readiness-timeout", "300"]
    for s in (*SETS, *extra):
        args += ["--set", s]
    return subprocess.Popen(
        args, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip


def _finished(name: str, proc: subprocess.Popen) -> bool:
    """Wait for one run; print its output's tail and return False if it failed."""
    stdout, _ = proc.communicate()
    if proc.returncode != 0:
        print(f"{name} run failed ({proc.returncode}):\n{stdout[-3000:]}", file=sys.stderr)
    return proc.returncode == 0


def table(results: dict[str, dict[str, dict[str, float]]]) -> str:
    """One row per run and hand."""
    head = (f"{'run':<7}{'block':<6}{'onset s':>8}  {'peak N':>13}  {'rise N/s':>13}  "
            f"{'mid rms N':>13}  {'decay s':>13}  {'hold std N':>13}"
            "   (raw / fed back)")  # fmt: skip
    rows = [head]
    for run, limbs in results.items():
        for limb, c in limbs.items():
            cells = [f"{c[f'raw_{k}']:6.1f}/{c[f'fed_{k}']:<6.1f}" for k in ("peak_n",)]
            cells += [f"{c[f'raw_{k}']:6.0f}/{c[f'fed_{k}']:<6.0f}" for k in ("rise_nps",)]
            cells += [f"{c[f'raw_{k}']:6.2f}/{c[f'fed_{k}']:<6.2f}" for k in ("band_rms_n",)]
            cells += [f"{c[f'raw_{k}']:6.2f}/{c[f'fed_{k}']:<6.2f}" for k in ("decay_s",)]
            cells += [f"{c[f'raw_{k}']:6.1f}/{c[f'fed_{k}']:<6.1f}" for k in ("hold_std_n",)]
            rows.append(f"{run:<7}{HANDS[limb]:<6}{c['onset_s']:8.2f}  " + "  ".join(cells))
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """Run (or read) both bags and print the table."""
    parser = argparse.ArgumentParser(
        prog="teleop bench bilateral_contact", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--out", help="record the two bags under this new directory")
    parser.add_argument("--bags", help="analyse DIR/shaped and DIR/flat instead of running")
    parser.add_argument(
        "--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
        help="extra parameter for both runs (repeatable), as teleop run --set",
    )  # fmt: skip
    parser.add_argument(
        "--runs", nargs="+", choices=list(ALL_RUNS), default=list(RUNS),
        help="which runs (default shaped flat; 'off' = no force feedback, needs --serial "
        "with three)",
    )  # fmt: skip
    parser.add_argument(
        "--serial", action="store_true",
        help="run the two one after the other (half the load)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.bags:
        root = Path(args.bags)
    else:
        root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bilateral_contact-"))
        root.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        domain = int(env.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 100)))
        wall = time.monotonic()
        if len(args.runs) > 2 and not args.serial:
            parser.error("more than two runs side by side need more DDS domains: use --serial")
        # One after the other: all in our domain; side by side: ours and 101.
        domains = [domain] * len(args.runs) if args.serial else run_domains(domain)
        procs = {}
        for name, d in zip(args.runs, domains, strict=False):
            procs[name] = start_run(root / name, (*ALL_RUNS[name], *args.set), d, env)
            if args.serial and not _finished(name, procs[name]):
                return 1
        if not args.serial:
            finished = [_finished(n, p) for n, p in procs.items()]  # wait for every run
            if not all(finished):
                return 1
        print(
            f"two runs of {SIM_S:g} s sim in {time.monotonic() - wall:.0f} s wall; bags in {root}"
        )
    names = args.runs if not args.bags else [n for n in ALL_RUNS if (root / n).exists()]
    recordings = {name: load_recording(root / name) for name in names}
    results = {
        name: {limb: contact_numbers(rec, limb) for limb in HANDS}
        for name, rec in recordings.items()
    }
    print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
