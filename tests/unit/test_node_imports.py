"""Node processes import only what they use: every graph start pays each import once per node.

``scipy.signal`` alone costs ~0.8 s of CPU to import (it pulls in scipy.stats),
and a bilateral graph starts eleven node processes at once on two cores. The
sims design no filter, so they must not import it (the IK and the TABLIS
controller do, for their filters). The check is on ``sys.modules`` of a fresh
interpreter, not on a time: it cannot be flaky.
"""

import subprocess
import sys

import pytest

from tablis_teleop.orchestrator.graph import REPO_ROOT

HEAVY = ("scipy.signal", "scipy.stats")


@pytest.mark.parametrize("module", ["sim.nodes.humanoid_sim", "sim.tablis.nodes.tablis_sim"])
def test_the_sims_do_not_import_the_filter_design_stack(module):
    code = f"import sys, {module}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "", f"{module} imports {out.stdout.strip()}"


def test_a_shaping_filter_still_designs_with_scipy_signal():
    """The lazy import is a real import: the filter comes out as before (a DC gain of low_gain)."""
    import numpy as np

    from tablis_teleop.core.haptics.shaping import BandShapingConfig, frequency_response

    config = BandShapingConfig()
    response = frequency_response(config, np.array([1e-4, 1e4]))
    assert response[0] == pytest.approx(config.low_gain, rel=1e-3)
    assert response[1] == pytest.approx(config.high_gain, rel=1e-3)
