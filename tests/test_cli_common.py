"""Helpers shared by the command modules (``pennaview.cli._common``)."""

from __future__ import annotations

import math

import pytest

from pennaview.cli._common import clock


@pytest.mark.parametrize(
    "seconds, text",
    [
        (0.0, "0:00"),
        (0.4, "0:00"),
        (59.4, "0:59"),
        (59.6, "1:00"),
        (75.0, "1:15"),
        (3599.4, "59:59"),
        (3599.6, "1:00:00"),
        (3725.0, "1:02:05"),
        (36000.0 * 3, "30:00:00"),
        (-5.0, "0:00"),  # a clock running backwards shows nothing left, not a negative time
        (math.inf, "--:--"),  # no progress yet: time left unknown
        (math.nan, "--:--"),
    ],
)
def test_clock(seconds, text):
    assert clock(seconds) == text
