"""Shared fixtures."""

import pytest

from support import small_config


@pytest.fixture
def cfg_small():
    return small_config()
