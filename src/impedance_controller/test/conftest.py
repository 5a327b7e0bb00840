"""Make this directory's helper modules (impedance_test_plant) importable under importlib mode."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from impedance_test_plant import run_spring  # noqa: E402


@pytest.fixture
def spring():
    return run_spring
