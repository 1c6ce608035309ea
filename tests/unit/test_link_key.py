"""The link key file: written private, read only when private and well formed."""

import os
import stat

import pytest

from tablis_teleop.cli import main
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.signing import key_fingerprint
from tablis_teleop.link_key import read_key, write_new_key


def test_keygen_writes_a_private_key_and_prints_only_its_fingerprint(tmp_path, capsys):
    path = tmp_path / "link.key"
    assert main(["keygen", str(path)]) == 0
    out = capsys.readouterr().out
    secret = read_key(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert key_fingerprint(secret) in out and secret.hex() not in out
    assert main(["keygen", str(path)]) == 2  # never overwritten
    assert read_key(path) == secret


def test_two_keys_differ(tmp_path):
    assert write_new_key(tmp_path / "a") != write_new_key(tmp_path / "b")


def test_unsafe_or_malformed_key_files_are_refused_naming_the_file(tmp_path):
    path = tmp_path / "k"
    write_new_key(path)
    os.chmod(path, 0o644)
    with pytest.raises(ConfigError, match="chmod 600") as err:
        read_key(path)
    assert str(path) in str(err.value)
    bad = tmp_path / "bad"
    bad.write_text("not a key\n")
    os.chmod(bad, 0o600)
    with pytest.raises(ConfigError, match="64 hex digits") as err:
        read_key(bad)
    assert "not a key" not in str(err.value)  # the content is not echoed
    with pytest.raises(ConfigError, match="cannot read"):
        read_key(tmp_path / "missing")
