"""Soft vs hard block contact through the bilateral graph (thesis 5.4, Fig 5.10-5.11).

Two ``bilateral_local`` runs on the ``contact_blocks`` scene (soft block,
3000 N/m, under the left hand; rigid block under the right hand), side by
side in their own DDS domains: the virtual operator's ``press`` intent moves
both grips 0.12 m down (the slave's hands ~0.115 m: onto the blocks and
~6 cm into them), holds 3 s and lifts. One run with the [impl] feedback
shaping (20 Hz HP x1 + 0.3 Hz LP x0.2), one flat (all band gains 1: the
slave force x 0.2 straight through). Read back from the bags:

* the soft block's fed-back force rises slower at the contact than the
  hard block's (max slope of the 50 ms moving average in the first 0.3 s);
* with shaping, the hard contact's fed-back force has less mid-band
  (1-10 Hz) energy than without.

What is printed but not asserted (``-s``): the mid-band decay time
(:func:`~tablis_teleop.analysis.metrics.decay_time_s`). Measured here it is
``inf`` in both runs, both blocks: the slave's hands chatter at 25-40 Hz for
the whole hold (raw peaks of 400-700 N on the hard block, std ~50-70 N),
so there is no mid-band ring that decays with shaping and persists without
it. That thesis claim is not reproduced by this chain. The chatter is the
bilateral loop's limit cycle: without force feedback (``teleop bench
bilateral_contact --runs off``) the same press holds 53.5 +- 1.0 N, and it
does not depend on lockstep timeouts (docs/experiments/bilateral.md, "Soft vs hard block contact").
"""

from __future__ import annotations

import os

import pytest
from system_helpers import assert_exact_lockstep, teleop_env

from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.benchmarks.bilateral_contact import (
    HANDS,
    RUNS,
    contact_numbers,
    run_domains,
    start_run,
)

pytestmark = [pytest.mark.slow]


@pytest.mark.timeout(2400)  # ~4 min on an idle 2-core machine; ~8 min at load 20
def test_soft_vs_hard_block_shaped_vs_flat_feedback(tmp_path):
    domain = int(os.environ["ROS_DOMAIN_ID"])
    procs = {
        name: start_run(tmp_path / name, extra, d, teleop_env())
        for (name, extra), d in zip(RUNS.items(), run_domains(domain), strict=True)
    }
    results = {}
    for name, proc in procs.items():
        stdout, _ = proc.communicate(timeout=2300)
        assert proc.returncode == 0, stdout[-5000:]
        assert "s of sim time reached" in stdout, stdout[-3000:]
        rec = load_recording(tmp_path / name)
        assert_exact_lockstep(stdout, rec)
        results[name] = {limb: contact_numbers(rec, limb) for limb in HANDS}

    for name, limbs in results.items():
        for limb, c in limbs.items():
            block = HANDS[limb]
            print(
                f"\n{name:6s} {block} ({limb}): onset {c['onset_s']:.2f} s; raw peak "
                f"{c['raw_peak_n']:.1f} N, rise {c['raw_rise_nps']:.0f} N/s, mid-band rms "
                f"{c['raw_band_rms_n']:.2f} N, decay {c['raw_decay_s']:.2f} s | fed back peak "
                f"{c['fed_peak_n']:.1f} N, rise {c['fed_rise_nps']:.0f} N/s, mid-band rms "
                f"{c['fed_band_rms_n']:.2f} N, decay {c['fed_decay_s']:.2f} s",
                end="",
            )
        soft, hard = limbs["left_hand"], limbs["right_hand"]
        # Both hands pressed on their blocks (a few tens of N held by the slave).
        assert soft["raw_peak_n"] > 20.0 and hard["raw_peak_n"] > 20.0, (name, soft, hard)
        # The soft block yields: its fed-back force rises slower than the hard one's.
        assert soft["fed_rise_nps"] < 0.75 * hard["fed_rise_nps"], (name, soft, hard)

    # Shaping takes energy out of the middle band of the hard contact's feedback.
    shaped, flat = results["shaped"]["right_hand"], results["flat"]["right_hand"]
    assert shaped["fed_band_rms_n"] < 0.8 * flat["fed_band_rms_n"], (shaped, flat)
