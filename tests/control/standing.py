"""A robot standing square, level, at rest: the controller tests' starting state."""

from __future__ import annotations

import numpy as np

from fistool.control.state import RobotState


def standing_state(robot, t: float = 0.0, v=(0.0, 0.0, 0.0)) -> RobotState:  # noqa: ANN001
    q = np.concatenate([leg.q_standing for leg in robot.legs])
    return RobotState(
        t,
        robot.q_standing[:3].copy(),
        np.array([1.0, 0, 0, 0]),
        np.array(v, dtype=float),
        np.zeros(3),
        q,
        np.zeros(len(q)),
        np.ones(len(robot.legs), bool),
    )
