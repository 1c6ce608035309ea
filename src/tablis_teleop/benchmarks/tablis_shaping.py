"""Benchmark: the force-feedback frequency shaping (thesis 5.4, Fig 5.8-5.9) and its Bode plot.

Prints ``|H|`` of :mod:`tablis_teleop.core.haptics.shaping` at a few
frequencies for the [impl] default (20 Hz high-pass x1 + 0.3 Hz low-pass
x0.2) and two other band-stop settings, times the feedback ratio 0.2 (the
overall master/slave force ratio), and the response of the discrete 1 kHz
filter to a hard contact (a 100 N step with a decaying 4 Hz ring, as a
slave hand hitting a rigid block): raw vs fed back.

Run: ``teleop bench tablis_shaping [--plot PATH]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from tablis_teleop.core.haptics.shaping import (
    BandShapingConfig,
    BandShapingFilter,
    frequency_response,
)

RATIO = 0.2
SETTINGS = {
    "impl default (HP 20 Hz x1 + LP 0.3 Hz x0.2)": BandShapingConfig(),
    "band-stop, mid x0.3, order 2": BandShapingConfig(
        low_gain=1.0, mid_gain=0.3, high_gain=1.0, low_cutoff_hz=1.0, high_cutoff_hz=15.0, order=2
    ),
    "flat (no shaping)": BandShapingConfig(low_gain=1.0, mid_gain=1.0, high_gain=1.0),
}
FREQS_HZ = np.array([0.01, 0.1, 0.3, 1.0, 3.0, 8.0, 20.0, 100.0, 400.0])


def contact(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A hard contact at 0.5 s: (100 N step, 4 Hz ring decaying in ~0.5 s) in N."""
    after = t_s >= 0.5
    tau = t_s - 0.5
    ring = np.where(after, 60.0 * np.exp(-tau / 0.25) * np.cos(2 * np.pi * 4.0 * tau), 0.0)
    return np.where(after, 100.0, 0.0), ring


def _filtered(config: BandShapingConfig, x: np.ndarray, dt: float) -> np.ndarray:
    f = BandShapingFilter(config, channels=1)
    return RATIO * np.array([f.step(np.array([v]), dt)[0] for v in x])


def main(argv: Sequence[str] | None = None) -> int:
    """Print the gains and the contact response; optionally write the Bode plot."""
    parser = argparse.ArgumentParser(
        prog="teleop bench tablis_shaping", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--plot", metavar="PATH", help="write the Bode magnitude + contact PNG")
    args = parser.parse_args(argv)
    print(f"|H(f)| x feedback ratio {RATIO}")
    print(f"{'setting':<46}" + "".join(f"{f:>8g}" for f in FREQS_HZ) + "  Hz")
    for name, config in SETTINGS.items():
        gains = RATIO * frequency_response(config, FREQS_HZ)
        print(f"{name:<46}" + "".join(f"{g:8.3f}" for g in gains))
    dt = 1e-3
    t = np.arange(0.0, 3.0, dt)
    step, ring = contact(t)
    raw = step + ring
    print("\nhard contact (100 N step + 4 Hz ring): fed-back force, N")
    print(f"{'setting':<46} {'peak':>7} {'ring p2p after 0.15 s':>22} {'at 3 s':>7}")
    outputs = {}
    for name, config in SETTINGS.items():
        y = _filtered(config, raw, dt)
        outputs[name] = y
        # The filter is linear: the ring's share of the output on its own, once the
        # contact's first 0.15 s (the impact, which should pass) are over.
        ring_out = _filtered(config, ring, dt)[(t > 0.65) & (t < 1.0)]
        print(f"{name:<46} {y.max():7.1f} {ring_out.max() - ring_out.min():22.2f} {y[-1]:7.2f}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (bode, resp) = plt.subplots(1, 2, figsize=(12, 4.5))
        freqs = np.logspace(-2, 2.7, 300)
        for name, config in SETTINGS.items():
            bode.semilogx(
                freqs, 20 * np.log10(RATIO * frequency_response(config, freqs)), label=name
            )
            resp.plot(t, outputs[name], label=name)
        resp.plot(t, RATIO * raw, "k:", label="raw x ratio")
        bode.set_xlabel("Hz")
        bode.set_ylabel("dB (x feedback ratio 0.2)")
        bode.grid(alpha=0.3, which="both")
        bode.legend(fontsize=7)
        bode.set_title("Bode magnitude of the fed-back force shaping")
        resp.set_xlabel("s")
        resp.set_ylabel("N")
        resp.legend(fontsize=7)
        resp.set_title("Hard contact: fed-back force")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=90)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
