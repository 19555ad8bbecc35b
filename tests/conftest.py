import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD, Vehicle


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture
def vehicle() -> Vehicle:
    """Hummingbird-like vehicle of the paper's Sec. V."""
    return HUMMINGBIRD
