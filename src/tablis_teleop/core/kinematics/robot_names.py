"""Which humanoids there are and which one runs by default (no Pinocchio import).

A robot is a description ``config/robots/NAME.yaml`` (loaded by
:mod:`tablis_teleop.core.kinematics.robot_model`); everything robot-specific
is derived from it. This module only names them, so a node's parameter
defaults can say which robot they mean without loading any model.
"""

from __future__ import annotations

from tablis_teleop.paths import CONFIG_DIR

#: ``config/robots/``: one description per humanoid.
ROBOT_CONFIG_DIR = CONFIG_DIR / "robots"
#: The humanoid every node, sim and benchmark drives unless told another
#: (``--robot NAME``, a node's ``robot`` parameter).
DEFAULT_ROBOT = "talos"


def described_robots() -> list[str]:
    """The names of the robots that have a description, sorted."""
    return sorted(p.stem for p in ROBOT_CONFIG_DIR.glob("*.yaml"))
