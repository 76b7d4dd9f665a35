"""The point-mass bounds on course times: closed forms where there are any."""

import math

import numpy as np
import pytest

from agilequad.evaluation.lower_bound import G, distance_bound, path_length, time_optimal


def _gate(x, y, z, yaw_deg=0.0, half=1.0):
    yaw = math.radians(yaw_deg)
    return [x, y, z, -math.sin(yaw), math.cos(yaw), half, half, 0.1]


def test_the_shortest_path_cuts_through_the_openings():
    # Two gates 10 m apart, the second 3 m to the side: the straight line to the near edge of the
    # second opening (x = 2) crosses the first at x = 1, its edge; with the second 5 m aside the
    # path bends at the first gate's edge.
    gates = np.array([_gate(0, 10, 2), _gate(3, 20, 2)])
    assert path_length(gates, (0, 0, 2)) == pytest.approx(math.hypot(2, 20), abs=1e-3)
    gates = np.array([_gate(0, 10, 2), _gate(5, 20, 2)])
    assert path_length(gates, (0, 0, 2)) == pytest.approx(math.hypot(1, 10) + math.hypot(3, 10), abs=1e-3)
    assert path_length(np.array([_gate(0, 10, 2)]), (0, 0, 2)) == pytest.approx(10, abs=1e-6)


def test_a_straight_dash_takes_the_level_flight_time():
    # 20 m straight ahead at the start's height: thrust tilted to hold altitude gives at most
    # sqrt(T/W^2 - 1) g forward, so t = sqrt(2 L / a); dipping inside the 2 m opening gains little.
    gates = np.array([_gate(0, 10, 2), _gate(0, 20, 2)])
    level = math.sqrt(2 * 20 / (math.sqrt(8) * G))
    result = time_optimal(gates, (0, 0, 2), nodes=4)
    assert result["feasible"]
    assert distance_bound(gates, (0, 0, 2)) < result["time_s"] <= level + 1e-3
    assert result["time_s"] > 0.95 * level
