import pytest

import lpjax


@pytest.fixture(autouse=True, scope="session")
def _float64():
    """The suite runs in float64 (the CPU default of lpjax runs); tests of float32 build
    float32 problems explicitly."""
    lpjax.set_precision("float64")


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """Drop compiled programs after each test file. A worker that kept them all reached the
    kernel's limit of 65530 memory mappings (three per fused kernel) near the end of the
    suite and died with a segmentation fault inside an XLA compile (lpjax.caches)."""
    yield
    lpjax.clear_caches()
