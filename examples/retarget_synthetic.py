"""Retarget a few synthetic human grasps to the ShadowHand and print what came out.

    python examples/retarget_synthetic.py

Uses the public API of :mod:`retargeting` only.
"""

import numpy as np

from retargeting import RobotHand, fit_pca, retarget, synthetic_grasps


def main() -> None:
    robot = RobotHand.from_hand("shadow")
    grasps = synthetic_grasps(100, seed=0)
    result = retarget(grasps.points, "shadow", robot=robot)
    print(f"kept {result.kept} of {result.n_input}, rejected {dict(result.rejected)}")
    print(f"median keypoint residual {1000 * np.median(result.residuals):.2f} mm, {result.ms_per_grasp:.2f} ms/grasp")
    e = fit_pca(result.commands, "shadow", robot.actuator_names)
    print("variance explained by 1..5 eigengrasps:", np.round(np.cumsum(e.explained_variance_ratio[:5]), 3))
    print("first eigengrasp, weight +1:", np.round(e.command([1.0]), 2))


if __name__ == "__main__":
    main()
