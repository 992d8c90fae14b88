import pytest

import lpjax


@pytest.fixture(autouse=True, scope="session")
def _float64():
    """The suite runs in float64 (the CPU default of lpjax runs); tests of float32 build
    float32 problems explicitly."""
    lpjax.set_precision("float64")
