"""Fixtures of the harness tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from harness_helpers import write_instances


@pytest.fixture
def small_set(tmp_path: Path) -> Path:
    """A directory of four instances, n = 4..6 (brute force is instant)."""
    write_instances(tmp_path / "instances", [4, 5, 6, 6])
    return tmp_path / "instances"
