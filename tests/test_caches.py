"""lpjax.clear_caches releases the code of compiled programs (lpjax.caches)."""
import os

import numpy as np
import pytest

import lpjax
from lpjax import solver


def _mappings():
    with open("/proc/self/maps") as f:
        return sum(1 for _ in f)


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="counts Linux memory mappings")
def test_clear_caches_releases_the_mappings_of_compiled_code_and_changes_no_result():
    """A compiled step holds memory mappings for its machine code until the caches are
    cleared; a process that keeps compiling reaches the kernel's limit (65530) and the next
    XLA compile segfaults. After clear_caches the mappings of the step are gone, lpjax's
    cache of built steps is empty, and the same run compiled again gives the same bits."""
    prob = lpjax.riemann_problem(left=(1.0, 0.0, 1.0), right=(0.125, 0.0, 0.1), gamma=1.4, n=64)
    lpjax.clear_caches()
    before = _mappings()
    first = lpjax.run(prob, 0.05)
    grown = _mappings() - before
    assert grown > 50, f"compiling a step added only {grown} mappings"
    assert solver._chunk_fn.cache_info().currsize > 0
    lpjax.clear_caches()
    assert solver._chunk_fn.cache_info().currsize == 0
    assert _mappings() - before < 0.2 * grown
    again = lpjax.run(prob, 0.05)
    np.testing.assert_array_equal(np.asarray(again.state.x), np.asarray(first.state.x))
    np.testing.assert_array_equal(np.asarray(again.state.P), np.asarray(first.state.P))
