"""The headless viewer of bench timing --viewer against a real foxglove-sdk server."""

from __future__ import annotations

import time

import foxglove

from tablis_teleop.benchmarks.foxglove_viewer import HeadlessViewer, ViewerStats, format_stats


def _wait(predicate, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not predicate():
        time.sleep(0.02)
    return bool(predicate())


def test_it_subscribes_to_every_channel_and_counts_messages_and_bytes():
    context = foxglove.Context()
    server = foxglove.start_server(host="127.0.0.1", port=0, context=context)
    try:
        small = foxglove.Channel("/a", message_encoding="json", context=context)
        large = foxglove.Channel("/b", message_encoding="json", context=context)
        viewer = HeadlessViewer(f"ws://127.0.0.1:{server.port}", connect_timeout_s=10.0)
        assert _wait(lambda: server.port and viewer.stats.connected_s is not None)
        # Only subscribed channels are sent: log until both subscriptions are in.
        deadline = time.monotonic() + 10.0
        while len(viewer.stats.topics) < 2 and time.monotonic() < deadline:
            small.log(b'{"x":1}')
            large.log(b'{"y":"' + b"z" * 100 + b'"}')
            time.sleep(0.05)
        before = {t: c.messages for t, c in viewer.stats.topics.items()}
        for _ in range(5):
            small.log(b'{"x":1}')
        assert _wait(lambda: viewer.stats.topics["/a"].messages == before["/a"] + 5)
        stats = viewer.close()
    finally:
        server.stop()
    assert viewer.error is None
    assert set(stats.topics) == {"/a", "/b"}
    assert stats.topics["/a"].payload_bytes == 7 * stats.topics["/a"].messages
    assert stats.topics["/b"].payload_bytes == 108 * stats.topics["/b"].messages
    lines = format_stats(stats)
    assert lines[0].startswith(f"viewer: {stats.messages} messages")
    assert lines[1].split()[0] == "/b"  # most bytes first


def test_a_viewer_that_never_connected_says_so():
    assert format_stats(ViewerStats()) == ["viewer: never connected"]
