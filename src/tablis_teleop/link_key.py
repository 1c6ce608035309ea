"""The link key: one 32-byte secret per deployment, in a file only its owner can read.

``teleop keygen PATH`` writes a new key (64 hex digits and a newline, mode
0600; an existing file is never overwritten). :func:`read_key` refuses a
file that others may read or write, or that does not hold exactly one key,
naming the file and what is wrong. Nothing here prints or logs the secret:
the fingerprint (:func:`~tablis_teleop.core.network.signing.key_fingerprint`)
is how logs and errors tell keys apart.
"""

from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.signing import KEY_BYTES, key_fingerprint

KEY_MODE = 0o600


def write_new_key(path: Path) -> str:
    """Write a fresh random key to ``path`` (mode 0600, must not exist); its fingerprint."""
    secret = secrets.token_bytes(KEY_BYTES)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, KEY_MODE)
    except FileExistsError:
        raise ConfigError(str(path), "key file", "exists", "refusing to overwrite a key") from None
    with os.fdopen(fd, "w") as out:
        out.write(secret.hex() + "\n")
    os.chmod(path, KEY_MODE)  # whatever the umask
    return key_fingerprint(secret)


def read_key(path: Path) -> bytes:
    """The secret in ``path``; ConfigError naming the file if it is unsafe or malformed."""
    try:
        info = path.stat()
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), "key file", None, f"cannot read: {exc.strerror}") from None
    mode = stat.S_IMODE(info.st_mode)
    if mode & 0o077:
        reason = "others may read or write it: chmod 600"
        raise ConfigError(str(path), "key file mode", oct(mode), reason)
    digits = text.strip()
    if len(digits) != 2 * KEY_BYTES or any(c not in "0123456789abcdefABCDEF" for c in digits):
        # Say what is there without showing it.
        shown = f"{len(digits)} characters"
        reason = f"expected {2 * KEY_BYTES} hex digits (teleop keygen)"
        raise ConfigError(str(path), "key", shown, reason)
    return bytes.fromhex(digits)
