"""Where the checkout's files are: the repository root and what lives under it.

The package runs from the checkout (``src/`` on the path, see the README), so
the configuration, the robot descriptions and the ``teleop`` command are found
from here, once.
"""

from __future__ import annotations

from pathlib import Path

#: The repository root (``config/``, ``src/``, ``sim/``, ``bringup_scripts/``).
REPO_ROOT = Path(__file__).resolve().parents[2]
#: ``config/``: graphs, parameters, robots, scenarios, link profiles.
CONFIG_DIR = REPO_ROOT / "config"
#: The command line entry point.
TELEOP = REPO_ROOT / "bringup_scripts" / "teleop"
