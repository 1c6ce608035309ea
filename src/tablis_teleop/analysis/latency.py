"""Per-hop latency from the StageStamp traces the pipeline messages carry.

A message whose trace reads ``tracker -> balance_assist -> ik_smoother ->
slave_stabilizer -> humanoid_sim`` gives, for every stage, its processing
time (published - received) and, for every hop, the transport time
(next.received - previous.published), all in wall time.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import numpy as np


def _stats_ms(values_ns: list[int]) -> dict[str, float]:
    v = np.asarray(values_ns, dtype=float) * 1e-6
    return {"count": int(v.size), "p50_ms": float(np.percentile(v, 50)),
            "p99_ms": float(np.percentile(v, 99)), "max_ms": float(v.max())}  # fmt: skip


def hop_latencies(traces: Iterable[list]) -> dict[str, dict[str, dict[str, float]]]:
    """``{"stages": {name: stats}, "hops": {"a -> b": stats}, "end_to_end": {...}}``.

    ``traces`` are lists of StageStamp-like objects (``stage``,
    ``received_wall_ns``, ``published_wall_ns``). Sources (received 0) have no
    processing time.
    """
    stages: dict[str, list[int]] = {}
    hops: dict[str, list[int]] = {}
    chains: dict[str, list[int]] = {}
    for trace in traces:
        trace = list(trace)
        for s in trace:
            if s.received_wall_ns > 0 and s.published_wall_ns >= s.received_wall_ns:
                stages.setdefault(s.stage, []).append(s.published_wall_ns - s.received_wall_ns)
        for a, b in itertools.pairwise(trace):
            if b.received_wall_ns > 0 and a.published_wall_ns > 0:
                hops.setdefault(f"{a.stage} -> {b.stage}", []).append(
                    b.received_wall_ns - a.published_wall_ns
                )
        if len(trace) >= 2 and trace[0].published_wall_ns > 0:
            name = " -> ".join(s.stage for s in trace)
            chains.setdefault(name, []).append(
                trace[-1].published_wall_ns - trace[0].published_wall_ns
            )
    return {
        "stages": {k: _stats_ms(v) for k, v in sorted(stages.items())},
        "hops": {k: _stats_ms(v) for k, v in hops.items()},
        "end_to_end": {k: _stats_ms(v) for k, v in chains.items() if len(v) >= 10},
    }
