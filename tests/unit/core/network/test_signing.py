"""Signed link frames: what passes, and each reason a frame is refused."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tablis_teleop.core.network.signing import (
    OVERHEAD_BYTES,
    TICKS_PER_S,
    Frame,
    Rejected,
    Signer,
    Verifier,
    channel_of,
    key_fingerprint,
)

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
MASTER, SLAVE = 1, 2
NOW = 1_766_000_000 * TICKS_PER_S  # a wall time in 2025, in 10 µs ticks


def pair(**verifier_args):
    return Signer(KEY, MASTER), Verifier(KEY, peer_link_id=MASTER, own_link_id=SLAVE,
                                         **verifier_args)  # fmt: skip


def test_a_signed_frame_passes_with_its_payload_channel_and_time():
    signer, verifier = pair()
    data = signer.sign(channel_of("/master/state"), b"\x00\x01cdr", NOW)
    assert len(data) == OVERHEAD_BYTES + 5
    frame = verifier.verify(data, NOW)
    assert frame == Frame(MASTER, channel_of("/master/state"), NOW, b"\x00\x01cdr")
    assert verifier.accepted == 1 and sum(verifier.rejected.values()) == 0


def test_timestamps_increase_even_when_the_clock_does_not():
    signer, verifier = pair()
    stamps = [verifier.verify(signer.sign(7, b"x", NOW), NOW).timestamp for _ in range(3)]
    assert stamps == [NOW, NOW + 1, NOW + 2]


def test_each_reason_is_counted():
    signer, verifier = pair()
    good = signer.sign(7, b"payload", NOW)
    assert verifier.verify(good, NOW).payload == b"payload"
    cases = {
        "unsigned": [b"\x00\x01\x00\x00raw cdr bytes of a message", good[:10], good + b"x"],
        "forged": [
            good[:-1] + bytes([good[-1] ^ 1]),  # tag
            good[:20] + b"Q" + good[21:],  # payload
            Signer(OTHER_KEY, MASTER).sign(7, b"payload", NOW + 5),  # another deployment's key
        ],
        "replayed": [good, Signer(KEY, SLAVE).sign(7, b"ours", NOW + 6)],
        "unknown_link": [Signer(KEY, 9).sign(7, b"third host", NOW + 7)],
        # A capture of a minute ago (its sender's clock was then).
        "too_old": [Signer(KEY, MASTER).sign(7, b"ancient", NOW - 61 * TICKS_PER_S)],
    }
    for reason, frames in cases.items():
        for data in frames:
            result = verifier.verify(data, NOW + 10)
            assert isinstance(result, Rejected) and result.reason == reason, (reason, result)
    assert verifier.rejected == {reason: len(frames) for reason, frames in cases.items()}
    assert verifier.accepted == 1


def test_a_first_frame_older_than_the_max_age_is_too_old():
    verifier = Verifier(KEY, peer_link_id=MASTER, own_link_id=SLAVE, max_age_s=60.0)
    old = Signer(KEY, MASTER).sign(7, b"x", NOW - 61 * TICKS_PER_S)
    assert verifier.verify(old, NOW).reason == "too_old"
    assert isinstance(
        verifier.verify(Signer(KEY, MASTER).sign(7, b"x", NOW - 59 * TICKS_PER_S), NOW), Frame
    )


def test_reordered_frames_within_the_window_pass_once_each():
    signer, verifier = pair(window_s=1.0)
    frames = [signer.sign(7, bytes([k]), NOW + k * 100) for k in range(5)]
    for k in (0, 3, 1, 4, 2):
        assert isinstance(verifier.verify(frames[k], NOW), Frame)
    assert all(verifier.verify(f, NOW).reason == "replayed" for f in frames)
    late = signer.sign(7, b"new", NOW + 2 * TICKS_PER_S)
    assert isinstance(verifier.verify(late, NOW), Frame)
    # The first frames are now more than the window behind the newest one.
    assert verifier.verify(frames[0], NOW).reason == "too_old"


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.integers(min_value=0), st.integers(min_value=0, max_value=7))
def test_any_flipped_bit_is_refused(payload, position, bit):
    signer, verifier = pair()
    data = bytearray(signer.sign(channel_of("/slave/limb_wrenches"), payload, NOW))
    data[position % len(data)] ^= 1 << bit
    assert isinstance(verifier.verify(bytes(data), NOW), Rejected)


def test_keys_are_checked_and_fingerprints_tell_them_apart():
    with pytest.raises(ValueError, match="32 bytes"):
        Signer(b"short", MASTER)
    with pytest.raises(ValueError, match="link id"):
        Signer(KEY, 256)
    assert key_fingerprint(KEY) != key_fingerprint(OTHER_KEY)
    assert len(key_fingerprint(KEY)) == 16 and KEY.hex()[:16] not in key_fingerprint(KEY)


def test_channels_are_stable_and_never_the_hello_channel():
    assert channel_of("/master/state") == channel_of("/master/state")
    assert channel_of("/master/state") != channel_of("/slave/limb_wrenches")
    assert all(channel_of(f"/topic{k}") != 0 for k in range(2000))
