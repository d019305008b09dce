"""The suite's own settings hold: hypothesis's timing checks do not fail a test on a busy machine
(a slow draw once failed CI's too_slow health check on a cheap strategy)."""

import time

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def test_the_slow_generation_health_check_is_off():
    assert HealthCheck.too_slow in settings.default.suppress_health_check


@given(st.integers(0, 1))
def test_a_slow_example_has_no_deadline(value):
    time.sleep(0.3 if value == 0 else 0.0)
