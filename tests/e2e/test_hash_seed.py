"""Same scenario and seed, same bytes, whatever the interpreter's hash seed.

A run must not depend on the iteration order of sets or str-keyed dicts built from
hashes; two processes with different PYTHONHASHSEED make any such dependence show.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path


def record(tmp_path: Path, hash_seed: str) -> str:
    out = tmp_path / f"corridor-{hash_seed}.mcap"
    env = {**os.environ, "PYTHONHASHSEED": hash_seed}
    subprocess.run(
        [sys.executable, "-m", "yamabico", "record", "corridor", "--seed", "7", "-o", str(out)],
        env=env,
        check=True,
        capture_output=True,
    )
    return hashlib.sha256(out.read_bytes()).hexdigest()


def test_two_hash_seeds_record_byte_identical_logs(tmp_path: Path) -> None:
    assert record(tmp_path, "1") == record(tmp_path, "2")
