"""Shared fixtures: small instances of every generator family."""

from __future__ import annotations

import pytest

from orderbench.generate import FAMILIES, generate

FAMILY_NAMES = tuple(FAMILIES)


def small_instance(family: str, n: int, seed: int):
    """An instance of ``family`` (the paper family is always n = 4)."""
    return generate(family, 4 if family == "paper" else n, seed)


@pytest.fixture(params=FAMILY_NAMES)
def family(request) -> str:
    return request.param
