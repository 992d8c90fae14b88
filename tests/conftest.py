import os

import pytest

# LLVM's optimisation level 0 for the suite's compiled programs (XLA's HLO passes are the
# same): the suite is bound by XLA compiles, and this makes most test files a quarter
# shorter. It changes the machine code, and results only by round-off: XLA's CPU backend
# does not reassociate floating point (no fast math)
# (tests/test_compiler.py::test_llvm_optimisation_level_changes_a_run_by_round_off_only).
# Tests whose runs outweigh their compiles (the calibration's gradients, a stiff mercury
# run) compile lpjax's programs at XLA's default level 2 (the fixture llvm_optimised).
# Set XLA_FLAGS yourself to override.
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()

import lpjax  # noqa: E402
from lpjax import compiler  # noqa: E402

OPTIMISED = dict(xla_backend_optimization_level=2)  # XLA's default level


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


@pytest.fixture
def llvm_optimised():
    """lpjax's programs compiled at LLVM's level 2 (XLA's default) within the test: for a
    test whose run takes longer than its compile (at level 0 the runs were 2.7 times (a 2D
    chunk) to 8.6 times (the calibration's gradient) slower)."""
    with compiler.override(**OPTIMISED):
        yield
