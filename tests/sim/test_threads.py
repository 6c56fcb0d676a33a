"""simulate's `threads`: how many threads a batch runs on changes nothing but the pool."""

from __future__ import annotations

import numpy as np
import pytest

import backhoe
from backhoe.errors import InputError


@pytest.fixture(scope="module")
def mini():
    return backhoe.load_machine("mini-backhoe")


def test_one_thread_gives_the_batch_of_every_core_bit_for_bit(mini):
    gains = {"kp": np.array([[100.0] * 3, [400.0] * 3, [900.0] * 3]),
             "kd": np.array([[20.0] * 3, [40.0] * 3, [60.0] * 3])}  # fmt: skip
    runs = [backhoe.simulate(mini, "paper-dig", gains=gains, cycle_loads=False, duration=1.0,
                             threads=t) for t in (None, 1)]  # fmt: skip
    assert runs[0].q.shape[0] == 3
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2"])
def test_bad_threads_is_one_line_naming_the_field(mini, bad):
    with pytest.raises(InputError, match="`threads`"):
        backhoe.simulate(mini, "paper-dig", threads=bad)
