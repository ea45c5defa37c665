"""ShadowHand eigengrasps from real human grasps (ContactPose via the authors' sh_eigen fits)
against the synthetic ones: figures and numbers for docs/results/README.md.

    MUJOCO_GL=egl .venv/bin/python docs/results/shadow_eigengrasps.py \
        --data /work/shared/data/contactpose_shadow --episodes 50 --seed 0

Reads the shipped ``robots/eigengrasps/shadow.json`` (real) and ``shadow_synthetic.json``,
the sh_eigen folder (mapped as ``dextgen-retarget joints --format sh_eigen`` does), and writes
into ``docs/results/``: ``shadow_real_covariance.png``, ``shadow_real_variance.png``,
``shadow_real_eigengrasps.png`` (first 7, mean -+ scale * component),
``shadow_real_vs_synthetic_variance.png`` and ``shadow_eigengrasps.json`` (all numbers).
``--episodes 0`` skips the scripted sphere grasps (the only slow part, ~1.3 s per episode).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from typing import Any

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EG = os.path.join(ROOT, "robots", "eigengrasps")


def subspace_angles_deg(a, b, k: int) -> list[float]:
    """Principal angles (degrees, ascending) between the spans of the first k components."""
    from scipy.linalg import subspace_angles

    return sorted(float(np.degrees(x)) for x in subspace_angles(a.components[:k].T, b.components[:k].T))


def reconstruct(e, U: np.ndarray, k: int, clip_weights: bool) -> np.ndarray:
    """Commands of the projection of U onto the first k eigengrasps (as the env would command)."""
    w = (U - e.mean) @ e.components[:k].T / e.scale[:k]
    if clip_weights:
        w = np.clip(w, -1.0, 1.0)
    return np.clip(e.mean + (w * e.scale[:k]) @ e.components[:k], -1.0, 1.0)


def joint_errors(robot, U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """|joint(U) - joint(V)| per actuated joint (rad): the servos hold ctrl = joint angle."""
    return np.abs(robot.denormalise_ctrl(U) - robot.denormalise_ctrl(V))


def error_stats(err: np.ndarray) -> dict[str, float]:
    per_grasp_rms = np.sqrt(np.mean(err**2, axis=1))
    return {"median_rad": float(np.median(err)), "p95_rad": float(np.percentile(err, 95)),
            "per_grasp_rms_median_rad": float(np.median(per_grasp_rms)),
            "per_grasp_rms_p95_rad": float(np.percentile(per_grasp_rms, 95))}


def plot_two_variances(files: list[tuple[str, object]], path: str) -> None:
    from retargeting.plots import _save, plt

    fig, ax = plt.subplots(figsize=(5.8, 3.9))
    for (label, e), style in zip(files, ("o-", "s--")):
        cum = np.cumsum(e.explained_variance_ratio)
        ax.plot(np.arange(1, len(cum) + 1), cum, style, label=f"{label} ({e.n_samples} grasps)")
    ax.set_xlabel("number of eigengrasps N")
    ax.set_ylabel("cumulative explained variance")
    ax.set_ylim(0, 1.02)
    ax.set_xticks(range(1, 21))
    ax.axvline(7, color="0.6", lw=0.8, ls=":")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("ShadowHand eigengrasps: real (ContactPose) vs synthetic", fontsize=10)
    _save(fig, path)


def scripted(spec, episodes: int, seed: int) -> dict:
    """``evaluate_scripted("shadow", "sphere", ...)`` with this GraspSpec (same episodes per seed)."""
    import mujoco

    from dextgen_ctrl.controller import PalmPoseController
    from dextgen_ctrl.hand_maps import HandCommandMap
    from dextgen_ctrl.scene import load_scene, object_info
    from dextgen_ctrl.scripted import run_episode, sample_episode

    model = load_scene("shadow", "sphere")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    controller = PalmPoseController(model, data, "shadow")
    hand_map = HandCommandMap(model)
    rng = np.random.default_rng(seed)
    rest = object_info("sphere", "shadow").half_height
    results = [run_episode(model, data, controller, hand_map, spec, sample_episode(rng, rest)) for _ in range(episodes)]
    failures: dict[str, int] = {}
    for r in results:
        if not r["success"]:
            failures[r["reason"]] = failures.get(r["reason"], 0) + 1
    return {"episodes": episodes, "seed": seed, "success_rate": float(np.mean([r["success"] for r in results])),
            "failures": failures}


@dataclasses.dataclass
class RealGrasps:
    """The sh_eigen grasps mapped onto the ShadowHand's actuators, and the shipped eigengrasps."""

    real: Any  #: ``shadow.json`` (the PCA of these grasps)
    synth: Any  #: ``shadow_synthetic.json``
    robot: Any  #: the ShadowHand (:class:`retargeting.robot_hand.RobotHand`)
    cmap: Any  #: the sh_eigen column map
    data: Any  #: the sh_eigen fits as read
    hold: dict[str, float]  #: the wrist columns held at 0, as the shipped file
    mapped: Any  #: the mapped grasps (``commands``, ``z``, ``clipped``)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", default="/work/shared/data/contactpose_shadow", help="the sh_eigen folder")
    p.add_argument("--episodes", type=int, default=50, help="scripted sphere episodes per posture (0: skip)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=HERE)
    return p.parse_args(argv)


def load_real(data_dir: str) -> RealGrasps:
    """Read the shipped files and the sh_eigen folder; stop when the shipped real file is not
    this data's PCA."""
    from retargeting.pca import Eigengrasps
    from retargeting.robot_hand import RobotHand
    from retargeting.sh_eigen import WRIST_COLUMNS, ShadowColumnMap, read_sh_eigen

    real = Eigengrasps.load(os.path.join(EG, "shadow.json"))
    synth = Eigengrasps.load(os.path.join(EG, "shadow_synthetic.json"))
    robot = RobotHand.from_hand("shadow")
    cmap = ShadowColumnMap(robot)
    data = read_sh_eigen(data_dir)
    hold = {n: 0.0 for n in WRIST_COLUMNS}  # as the shipped file (dextgen-retarget joints --wrist hold)
    mapped = cmap.map(data.angles, hold=hold)
    if not np.allclose(real.mean, mapped.commands.mean(axis=0), atol=1e-9):
        raise SystemExit("robots/eigengrasps/shadow.json is not the PCA of this data: regenerate it")
    return RealGrasps(real, synth, robot, cmap, data, hold, mapped)


def write_figures(g: RealGrasps, out_dir: str) -> object:
    """The four figures into ``out_dir``; returns what ``plot_eigengrasps`` reports."""
    from retargeting.plots import plot_covariance, plot_eigengrasps, plot_variance

    os.makedirs(out_dir, exist_ok=True)
    robot, cmap = g.robot, g.cmap
    labels = [f"{c.name} ({c.joint})" for c in cmap.columns]
    Xz = g.mapped.z[:, [robot.z_names.index("robot0:" + c.joint) for c in cmap.columns]]
    plot_covariance(Xz, labels, os.path.join(out_dir, "shadow_real_covariance.png"),
                    title=f"ShadowHand joints of {len(g.data)} ContactPose grasps: covariance, rad² (diagonal zeroed)")
    plot_variance(g.real, os.path.join(out_dir, "shadow_real_variance.png"))
    eigengrasp_plot = plot_eigengrasps(g.real, robot, os.path.join(out_dir, "shadow_real_eigengrasps.png"),
                                       n=7, size=300)
    plot_two_variances([("real: ContactPose via sh_eigen", g.real), ("synthetic: retargeting/human_hand.py", g.synth)],
                       os.path.join(out_dir, "shadow_real_vs_synthetic_variance.png"))
    return eigengrasp_plot


def reconstruction_7(g: RealGrasps) -> dict:
    """Joint errors of the real grasps projected onto the first 7 real and synthetic
    eigengrasps (weights free and clipped to +-1), the share of weights outside +-1, and the
    median error per joint."""
    robot, U = g.robot, g.mapped.commands
    rec = {}
    for name, e in (("real", g.real), ("synthetic", g.synth)):
        for clip in (False, True):
            V = reconstruct(e, U, 7, clip)
            key = f"{name}{'_weights_clipped' if clip else ''}"
            rec[key] = error_stats(joint_errors(robot, U, V))
        w = (U - e.mean) @ e.components[:7].T / e.scale[:7]
        rec[name]["weights_outside_pm1_fraction"] = float(np.mean(np.abs(w) > 1.0 + 1e-9))
        err = joint_errors(robot, U, reconstruct(e, U, 7, False))
        rec[name]["per_joint_median_rad"] = {a.split("A_")[-1]: float(v) for a, v in zip(e.actuators, np.median(err, axis=0))}
    return rec


def alternative_th1_flipped(g: RealGrasps) -> tuple[Any, dict]:
    """Sensitivity: the thumb's distal column read with the opposite sign (the spec's range
    [0, 1.571] mapped onto ours [-1.571, 0]), which the kinematic check in
    retargeting/sh_eigen.py rejects. Returns its eigengrasps and their numbers."""
    from retargeting.pca import fit_pca, variance_explained
    from retargeting.sh_eigen import ShadowColumnMap

    alt_cols = tuple(dataclasses.replace(c, sign=-1.0) if c.name == "th1" else c for c in g.cmap.columns)
    alt_map = ShadowColumnMap(g.robot, alt_cols).map(g.data.angles, hold=g.hold)
    alt = fit_pca(alt_map.commands, "shadow", g.robot.actuator_names)
    return alt, {"clipped": alt_map.clipped, "variance_2": variance_explained(alt, 2),
                 "variance_7": variance_explained(alt, 7),
                 "principal_angles_deg_vs_real": {f"k{k}": subspace_angles_deg(g.real, alt, k) for k in (2, 7)}}


def alternative_wrist_from_data(g: RealGrasps) -> dict:
    """The wrist columns kept (the authors' 20-column PCA): what they take."""
    from retargeting.pca import fit_pca, variance_explained

    wr = g.cmap.map(g.data.angles)
    e_wr = fit_pca(wr.commands, "shadow", g.robot.actuator_names)
    return {
        "clipped": wr.clipped, "variance_2": variance_explained(e_wr, 2), "variance_7": variance_explained(e_wr, 7),
        "wrist_variance_share": float(np.sum(wr.commands[:, :2].var(0)) / np.sum(wr.commands.var(0))),
        "wrist_loading_first7": [round(float(np.linalg.norm(c[:2])), 3) for c in e_wr.components[:7]],
        "principal_angles_deg_vs_real": {f"k{k}": subspace_angles_deg(g.real, e_wr, k) for k in (2, 7)}}


def closed_posture(files: list[tuple[str, Any]]) -> tuple[dict, dict]:
    """The scripted ShadowHand sphere grasp's closed posture in each 7-eigengrasp space:
    weights, errors of the reconstructed ctrl, and the grasp spec with that posture. Returns
    (numbers per name, grasp spec per name, the original's included)."""
    import mujoco

    from dextgen_ctrl.hand_maps import HandCommandMap
    from dextgen_ctrl.scene import load_scene
    from dextgen_ctrl.scripted import grasp_spec

    model = load_scene("shadow", "sphere")
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    hm = HandCommandMap(model)
    spec = grasp_spec("shadow", "sphere")
    closed = d.ctrl[hm.actuator_ids].copy()
    for n, v in spec.closed.items():
        closed[hm.names.index(n)] = v
    x = hm.from_ctrl(closed)
    use = {}
    variants = {"original": spec}
    for name, e in files:
        if tuple(e.actuators) != hm.names:
            raise SystemExit(f"{name} eigengrasps: actuators differ from the scene's")
        w = e.components[:7] @ (x - e.mean) / e.scale[:7]
        xh = e.command(np.clip(w, -1.0, 1.0))
        ctrl_h = hm.to_ctrl(xh)
        err = np.abs(ctrl_h - closed)
        worst = np.argsort(err)[::-1][:4]
        use[name] = {"weights": [round(float(v), 4) for v in w], "weights_clipped": bool(np.any(np.abs(w) > 1)),
                     "error_max_rad": float(err.max()), "error_rms_rad": float(np.sqrt(np.mean(err**2))),
                     "error_median_rad": float(np.median(err)),
                     "worst": {hm.names[i].split("A_")[-1]: [round(float(closed[i]), 3), round(float(ctrl_h[i]), 3)] for i in worst}}
        variants[name] = dataclasses.replace(spec, closed={n: float(v) for n, v in zip(hm.names, ctrl_h)})
    return use, variants


def main(argv: list[str] | None = None) -> int:
    from retargeting.pca import variance_explained

    args = parse_args(argv)
    g = load_real(args.data)
    real, synth, robot, U = g.real, g.synth, g.robot, g.mapped.commands
    out: dict = {"data": os.path.abspath(args.data), "kept": len(g.data), "rejected": dict(g.data.rejected),
                 "clipped": g.mapped.clipped}
    out["eigengrasp_plot"] = write_figures(g, args.out)
    out["variance"] = {name: {"variance_2": variance_explained(e, 2), "variance_7": variance_explained(e, 7)}
                       for name, e in (("real", real), ("synthetic", synth))}
    out["principal_angles_deg"] = {f"k{k}": subspace_angles_deg(real, synth, k) for k in (2, 7)}
    out["reconstruction_7"] = reconstruction_7(g)
    out["real_data_spread_rad"] = {"median_abs_dev_from_mean": float(np.median(np.abs(robot.denormalise_ctrl(U) - robot.denormalise_ctrl(U.mean(0)))))}
    alt, out["alternative_th1_flipped"] = alternative_th1_flipped(g)
    out["alternative_wrist_from_data"] = alternative_wrist_from_data(g)
    use, variants = closed_posture([("real", real), ("synthetic", synth), ("alternative_th1_flipped", alt)])
    if args.episodes > 0:
        for name, sp in variants.items():
            print(f"scripted {name}: {args.episodes} episodes", file=sys.stderr)
            use.setdefault(name, {})["scripted"] = scripted(sp, args.episodes, args.seed)
    out["scripted_closed_posture"] = use
    out["command"] = "MUJOCO_GL=egl .venv/bin/python docs/results/shadow_eigengrasps.py " + " ".join(sys.argv[1:] if argv is None else argv)
    with open(os.path.join(args.out, "shadow_eigengrasps.json"), "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
