"""Where operator samples come from: the source interface and its factory.

A source is polled once per control cycle with the cycle's time ``t_s``
(seconds since the tracker started) and returns the newest
:class:`~tablis_teleop.core.operator.sample.OperatorSample` it has, or
``None`` if it has none yet. Returning the same sample again (same ``t_s``)
means "no new data": the tracker detects dropouts from that, so a source
never invents data it does not have.

Kinds (``make_source``):

* ``scenario``: a generated operator motion (:mod:`.scenarios`), a fresh
  sample every cycle;
* ``replay``: a recorded tracker file (:mod:`.replay`), the latest recorded
  sample at or before the playback time;
* ``tablis``: the exoskeleton cockpit (:mod:`.tablis_source`): the node's
  /master/state subscription pushes each MasterState into the source
  (``push``); ``sample`` converts the newest one (world-frame hands and
  feet, virtual-floor foot forces, COM target from the support feet).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import TYPE_CHECKING

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.operator.sample import OperatorSample

if TYPE_CHECKING:
    from tablis_teleop.core.operator.tablis_source import TablisSourceConfig

SOURCE_KINDS = ("scenario", "replay", "tablis")


class OperatorSource(ABC):
    """A stream of operator samples polled by time (see module docstring)."""

    #: Short description for logs and status, e.g. ``"scenario walk_forward"``.
    description: str = ""

    @abstractmethod
    def sample(self, t_s: float) -> OperatorSample | None:
        """The newest sample available at tracker time ``t_s`` (s), or None."""

    def finished(self, t_s: float) -> bool:
        """True once the source has nothing more to play at ``t_s`` (live sources: never)."""
        return False


def make_source(
    kind: str,
    *,
    scenario: str = "",
    replay_file: str = "",
    replay_speed: float = 1.0,
    replay_topic: str = "",
    tablis: TablisSourceConfig | None = None,
    source_name: str = "parameters",
) -> OperatorSource:
    """Build the source of ``kind`` (one of :data:`SOURCE_KINDS`).

    Args:
        kind: ``scenario``, ``replay`` or ``tablis``.
        scenario: a ``config/scenarios`` name or a scenario YAML path (kind scenario).
        replay_file: a CSV or MCAP recording (kind replay), see :mod:`.replay`.
        replay_speed: playback speed factor (kind replay; 2.0 = twice as fast).
        replay_topic: MCAP topic to play; empty = the only tracker channel.
        tablis: the TABLIS source's configuration (kind tablis; None: defaults).
        source_name: where these values came from, for error messages.

    Raises:
        ConfigError: unknown kind, a missing or malformed scenario or
            recording (naming the file and line or record).

    """
    # Imported here so that a scenario-only process never loads the MCAP readers.
    if kind == "scenario":
        from tablis_teleop.core.operator.scenarios import scenario_from_file

        return scenario_from_file(scenario)
    if kind == "replay":
        from tablis_teleop.core.operator.replay import ReplayConfig, ReplayPlayer, load_recording

        if not replay_file:
            raise ConfigError(source_name, "replay_file", replay_file, "source replay needs a file")
        recording = load_recording(Path(replay_file), topic=replay_topic)
        return ReplayPlayer(recording, ReplayConfig(speed=replay_speed))
    if kind == "tablis":
        from tablis_teleop.core.operator.tablis_source import TablisSource

        return TablisSource(tablis)
    raise ConfigError(source_name, "source", kind, f"not one of {list(SOURCE_KINDS)}")
