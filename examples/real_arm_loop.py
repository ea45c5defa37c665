"""A trained policy driving an arm through Pink, with no simulator in the loop.

    python examples/real_arm_loop.py --policy docs/results/parallel_jaw_reach_s0 --episodes 100 --json

The deployment path end to end, for ``DextGen/ParallelJawReach-v2``: each 0.04 s period the
policy sees the palm (forward kinematics of the measured joints on the Pinocchio model) and the
goal, its action becomes a palm pose (the env's rule: the measured palm plus ``0.05 m * a``,
clipped to the workspace, palm facing down), :class:`~dextgen_ctrl.pink_controller.PinkPalmPoseController`
turns it into arm joint targets, and they go to the arm through :class:`ArmInterface`.
:class:`FakeArm` stands in for a real one: it integrates the commanded targets at 25 Hz
(each period the joints move to the targets, at most the Panda's velocity limits).
Kinematics only: no dynamics, servo lag or contact. MuJoCo reads the robot descriptions when
the model is built; the loop makes no MuJoCo call (``tests/test_pink_controller.py`` checks).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pinocchio as pin

from dextgen_ctrl import (ARM_HOME, CONTROL_PERIOD, PANDA_VELOCITY_LIMITS, ArmInterface, ControllerParams,
                          PinkPalmPoseController, make_controller, rot6d_from_matrix)
from dextgen_ctrl.envs import layout as L  # the Reach env's boxes, action scale and success radius

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_POLICY = ROOT / "docs" / "results" / "parallel_jaw_reach_s0"
EPISODE_STEPS = 50  #: the env's episode (2 s)


class FakeArm:
    """An :class:`ArmInterface` that integrates the commanded targets at 25 Hz: at each
    :meth:`advance` the joints move toward the last targets by at most ``v_max * period``."""

    def __init__(self, q: np.ndarray, period: float = CONTROL_PERIOD) -> None:
        self.q = np.array(q, dtype=float)
        self.period = period
        self.velocity = np.zeros(7)  #: the joint velocity of the last period (rad/s)
        self._target = self.q.copy()

    def read_joint_positions(self) -> np.ndarray:
        return self.q.copy()

    def send_joint_targets(self, q: np.ndarray) -> None:
        self._target[:] = q

    def advance(self) -> None:
        step = np.clip(self._target - self.q, -PANDA_VELOCITY_LIMITS * self.period,
                       PANDA_VELOCITY_LIMITS * self.period)
        self.q += step
        self.velocity = step / self.period


class ReachTask:
    """``ParallelJawReach-v2``'s observation, action rule, start and goal boxes and success test
    (:mod:`dextgen_ctrl.envs.layout`), on the Pinocchio model instead of the simulation."""

    def __init__(self, controller: PinkPalmPoseController) -> None:
        self.ctrl = controller
        self.model, self.palm = controller.model, controller.robot.palm_frame
        self.data = self.model.createData()
        self.q_home = controller.robot.q_home.copy()
        pin.framesForwardKinematics(self.model, self.data, self.q_home)
        self.home_rotation = self.data.oMf[self.palm].rotation.copy()  # palm facing down
        self.workspace = L.WORKSPACE.copy()
        self.workspace[2, 0] = max(self.workspace[2, 0], controller.min_palm_height)

    def _fk(self, q_arm: np.ndarray) -> pin.SE3:
        q = self.q_home.copy()
        q[:7] = q_arm
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.palm]

    def start_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Arm joints with the palm at a random ``PALM_START`` point facing down (damped least
        squares from the home posture, as the env's reset)."""
        target = pin.SE3(self.home_rotation, rng.uniform(L.PALM_START[:, 0], L.PALM_START[:, 1]))
        q = self.q_home.copy()
        lo, hi = self.model.lowerPositionLimit[:7], self.model.upperPositionLimit[:7]
        for _ in range(50):
            pin.framesForwardKinematics(self.model, self.data, q)
            err = pin.log6(self.data.oMf[self.palm].actInv(target)).vector
            if np.abs(err).max() < 1e-6:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, self.palm, pin.LOCAL)[:, :7]
            q[:7] = np.clip(q[:7] + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err), lo, hi)
        return q[:7].copy()

    def observe(self, q_arm: np.ndarray, qdot_arm: np.ndarray, goal: np.ndarray) -> dict[str, np.ndarray]:
        q = self.q_home.copy()
        q[:7] = q_arm
        v = np.zeros(self.model.nv)
        v[:7] = qdot_arm
        pin.forwardKinematics(self.model, self.data, q, v)
        T = pin.updateFramePlacement(self.model, self.data, self.palm)
        twist = pin.getFrameVelocity(self.model, self.data, self.palm, pin.LOCAL_WORLD_ALIGNED)
        obs = np.concatenate([T.translation, rot6d_from_matrix(T.rotation), q[7:], twist.linear, twist.angular])
        return {"observation": obs, "achieved_goal": T.translation.copy(), "desired_goal": goal.copy()}

    def command(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The env's palm command: measured palm + 0.05 m * a (clipped), palm facing down."""
        a = np.clip(np.asarray(action, dtype=float)[:3], -1.0, 1.0)
        pos = self.ctrl.palm_pose()[0] + L.ACTION_SCALE * a
        return np.clip(pos, self.workspace[:, 0], self.workspace[:, 1]), self.home_rotation


def run_episode(policy, task: ReachTask, controller: PinkPalmPoseController, arm: FakeArm,
                rng: np.random.Generator) -> tuple[bool, float]:
    """One Reach episode; returns (success at the last step, final palm-goal distance in m)."""
    goal = rng.uniform(L.REACH_GOAL[:, 0], L.REACH_GOAL[:, 1])
    arm.q[:], arm.velocity[:] = task.start_configuration(rng), 0.0
    arm.send_joint_targets(arm.q)
    controller.reset()  # from the arm's joints
    for _ in range(EPISODE_STEPS):
        obs = task.observe(arm.read_joint_positions(), arm.velocity, goal)
        controller.anchor_to_palm()  # policy -> palm pose
        controller.set_target(*task.command(policy.act(obs)))
        controller.step()  # -> Pink -> joint targets, sent to the arm
        arm.advance()
    dist = float(np.linalg.norm(task._fk(arm.q).translation - goal))
    return dist < L.DISTANCE_THRESHOLD, dist


def evaluate(policy_dir: Path = DEFAULT_POLICY, episodes: int = 100, seed: int = 0) -> dict:
    from policies.evaluate import load_policy

    policy = load_policy(policy_dir)
    if policy.env_id != "DextGen/ParallelJawReach-v2":
        raise ValueError(f"{policy_dir}: a policy of {policy.env_id}; this loop runs DextGen/ParallelJawReach-v2")
    arm = FakeArm(ARM_HOME)  # (in the joint ranges: the controller refuses positions outside them)
    # the env's controller tuning (its posture cost); no servo feed-forward: the arm has no lag
    controller = make_controller("parallel_jaw", "pink", params=ControllerParams(posture_cost=L.POSTURE_COST),
                                 arm=arm)
    assert isinstance(arm, ArmInterface)
    task = ReachTask(controller)
    rng = np.random.default_rng(seed)
    results = [run_episode(policy, task, controller, arm, rng) for _ in range(episodes)]
    dists = np.array([r[1] for r in results])
    return {"policy": str(policy_dir), "episodes": episodes, "seed": seed,
            "success_rate": float(np.mean([r[0] for r in results])),
            "final_distance_m_median": float(np.median(dists)), "final_distance_m_max": float(dists.max())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", type=Path, default=DEFAULT_POLICY, help="run directory with policy.pt")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    result = evaluate(args.policy, args.episodes, args.seed)
    print(json.dumps(result) if args.json else "\n".join(f"{k}: {v}" for k, v in result.items()))


if __name__ == "__main__":
    main()
