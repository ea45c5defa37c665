"""Hand-designed eigengrasps for hands without human data: a small table of named postures.

Each posture gives the value of every independent joint (radians or metres, by the joint's name
without prefix; omitted joints stay at the reference); it is converted to normalised actuator
commands through the hand's own model, and the eigengrasps are the principal components of the
table (so the first one is the dominant open/close synergy).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from retargeting.pca import Eigengrasps, fit_pca
from retargeting.robot_hand import RobotHand, _short

_PI = float(np.pi)

POSTURES: dict[str, dict[str, dict[str, float]]] = {
    "parallel_jaw": {
        "open": {"panda_finger_joint1": 0.04},
        "wide_grasp": {"panda_finger_joint1": 0.03},
        "medium_grasp": {"panda_finger_joint1": 0.02},
        "small_grasp": {"panda_finger_joint1": 0.01},
        "closed": {"panda_finger_joint1": 0.0},
    },
    "barrett": {
        # spread 0: fingers 1 and 2 side by side, opposite finger 3 (the "thumb")
        "open": {"f1_spread": 0.0, "f1_prox": 0.0, "f2_prox": 0.0, "f3_prox": 0.0},
        "cylindrical_power": {"f1_spread": 0.0, "f1_prox": 1.6, "f2_prox": 1.6, "f3_prox": 1.6},
        "cylindrical_half": {"f1_spread": 0.0, "f1_prox": 0.9, "f2_prox": 0.9, "f3_prox": 0.9},
        "hook": {"f1_spread": 0.0, "f1_prox": 1.2, "f2_prox": 1.2, "f3_prox": 0.0},
        # spread pi/3: the three fingers 120 degrees apart
        "spherical_power": {"f1_spread": _PI / 3, "f1_prox": 1.5, "f2_prox": 1.5, "f3_prox": 1.5},
        "spherical_precision": {"f1_spread": _PI / 3, "f1_prox": 0.9, "f2_prox": 0.9, "f3_prox": 0.9},
        "tripod_open": {"f1_spread": _PI / 3, "f1_prox": 0.3, "f2_prox": 0.3, "f3_prox": 0.3},
        # spread pi/2: fingers 1 and 2 face each other, finger 3 out of the way
        "two_finger_pinch": {"f1_spread": _PI / 2, "f1_prox": 1.3, "f2_prox": 1.3, "f3_prox": 0.0},
        "two_finger_open": {"f1_spread": _PI / 2, "f1_prox": 0.3, "f2_prox": 0.3, "f3_prox": 0.0},
        "precision_pinch": {"f1_spread": 0.0, "f1_prox": 1.1, "f2_prox": 1.1, "f3_prox": 1.1},
    },
}


def posture_commands(robot: RobotHand, table: dict[str, dict[str, float]]) -> tuple[list[str], np.ndarray]:
    """Names and (P, nu) normalised commands of a posture table."""
    short = {_short(n): k for k, n in enumerate(robot.z_names)}
    names, rows = [], []
    for name, values in table.items():
        z = robot.z_ref.copy()
        for joint, v in values.items():
            if _short(joint) not in short:
                raise ValueError(f"posture {name!r}: {robot.name} has no independent joint {joint!r}; known: {', '.join(short)}")
            z[short[_short(joint)]] = v
        z = np.clip(z, robot.z_lower, robot.z_upper)
        names.append(name)
        rows.append(robot.actuator_commands(robot.q_from_z(z)))
    return names, np.array(rows)


def designed_eigengrasps(hand: str, robot: RobotHand | None = None) -> Eigengrasps:
    """Eigengrasps of the named postures of ``hand`` (``barrett``, ``parallel_jaw``)."""
    if hand not in POSTURES:
        raise ValueError(f"no posture table for hand {hand!r}; known: {', '.join(POSTURES)}")
    robot = robot or RobotHand.from_hand(hand)
    names, U = posture_commands(robot, POSTURES[hand])
    digest = hashlib.sha256(json.dumps(POSTURES[hand], sort_keys=True).encode()).hexdigest()
    source = {
        "description": f"hand-designed: PCA of {len(names)} named postures of retargeting/postures.py "
        f"({', '.join(names)}), no human data",
        "postures": names,
        "inputs_sha256": digest,
        "tool": "dextgen-retarget (retargeting.postures.designed_eigengrasps)",
    }
    return fit_pca(U, hand, robot.actuator_names, source=source)
