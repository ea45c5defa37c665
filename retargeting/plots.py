"""PNG figures: the covariance of the joint data (diagonal zeroed), the cumulative explained
variance, and the first eigengrasps shown on the robot hand (mean +- scale * component).

The hand is rendered offscreen with ``mujoco.Renderer`` (set ``MUJOCO_GL=egl`` where there is no
display). If rendering fails, a matplotlib 3-D stick figure of the robot's keypoint frames is
drawn instead and :func:`plot_eigengrasps` returns ``"sticks"``.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from retargeting.files import atomic_write  # noqa: E402
from retargeting.pca import Eigengrasps  # noqa: E402
from retargeting.robot_hand import RobotHand, _short  # noqa: E402


def _save(fig: plt.Figure, path: str) -> None:
    def write(f):
        fig.savefig(f, format="png", dpi=110, bbox_inches="tight")

    atomic_write(path, write)
    plt.close(fig)


def plot_covariance(commands: np.ndarray, names: list[str], path: str,
                    title: str = "covariance of actuator commands (diagonal zeroed)") -> None:
    """Covariance of the data (default: normalised actuator commands) with its diagonal set to zero."""
    C = np.cov(np.asarray(commands).T) if len(commands) > 1 else np.zeros((len(names), len(names)))
    C = np.atleast_2d(C).copy()
    np.fill_diagonal(C, 0.0)
    v = max(float(np.max(np.abs(C))), 1e-9)
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    im = ax.imshow(C, cmap="RdBu_r", vmin=-v, vmax=v)
    labels = [_short(n) for n in names]
    ax.set_xticks(range(len(labels)), labels, rotation=90, fontsize=7)
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_title(title)
    fig.colorbar(im, ax=ax, shrink=0.8)
    _save(fig, path)


def plot_variance(e: Eigengrasps, path: str) -> None:
    """Cumulative explained variance against the number of eigengrasps."""
    cum = np.cumsum(e.explained_variance_ratio)
    k = np.arange(1, len(cum) + 1)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(k, cum, "o-")
    ax.set_xlabel("number of eigengrasps")
    ax.set_ylabel("cumulative explained variance")
    ax.set_ylim(0, 1.02)
    ax.set_xticks(k)
    ax.grid(alpha=0.3)
    ax.set_title(f"{e.hand}: {e.n_samples} samples")
    _save(fig, path)


def _render(robot: RobotHand, qs: list[np.ndarray], size: int = 240) -> list[np.ndarray]:
    import mujoco

    m = robot.mj_model
    d = mujoco.MjData(m)
    renderer = mujoco.Renderer(m, size, size)
    try:
        # frame the moving parts, look at the palm side from an oblique direction
        ids = [i for i, f in enumerate(robot.model.frames) if f.type.name in ("BODY", "OP_FRAME") and f.parentJoint > 0]
        pts = np.concatenate([robot.frame_positions(q, ids) for q in qs])
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        extent = float(np.max(np.linalg.norm(pts - centre, axis=1)))
        d.qpos[:] = robot.mj_qpos(qs[0])
        mujoco.mj_forward(m, d)
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "palm")
        R = d.site_xmat[sid].reshape(3, 3) if sid >= 0 else np.eye(3)
        v = R @ np.array([0.35, -0.45, 1.0])  # mostly along the palm normal (site z)
        v /= np.linalg.norm(v)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = centre
        cam.distance = max(2.6 * extent, 0.12)
        cam.azimuth = float(np.degrees(np.arctan2(-v[1], -v[0])))
        cam.elevation = float(np.degrees(np.arcsin(np.clip(-v[2], -1, 1))))
        images = []
        for q in qs:
            d.qpos[:] = robot.mj_qpos(q)
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, cam)
            images.append(renderer.render().copy())
        return images
    finally:
        renderer.close()


def plot_eigengrasps(e: Eigengrasps, robot: RobotHand, path: str, n: int = 3, size: int = 240) -> str:
    """Grid: row i = eigengrasp i at weights -1, 0, +1 (images ``size`` pixels square).
    Returns ``"rendered"`` or ``"sticks"``."""
    n = max(1, min(n, e.k))
    weights = (-1.0, 0.0, 1.0)
    qs = []
    for i in range(n):
        for w in weights:
            wv = np.zeros(i + 1)
            wv[i] = w
            qs.append(robot.q_from_commands(e.command(wv)))
    mode = "rendered"
    try:
        images = _render(robot, qs, size)
    except Exception:  # no GL context: fall back to keypoint sticks
        mode, images = "sticks", None
    fig = plt.figure(figsize=(3 * len(weights), 3 * n))
    ids = [i for i, f in enumerate(robot.model.frames) if f.type.name in ("BODY", "OP_FRAME")]
    for r in range(n):
        for c, w in enumerate(weights):
            k = r * len(weights) + c
            title = f"eigengrasp {r + 1}, w = {w:+.0f}"
            if images is not None:
                ax = fig.add_subplot(n, len(weights), k + 1)
                ax.imshow(images[k])
                ax.axis("off")
            else:
                ax = fig.add_subplot(n, len(weights), k + 1, projection="3d")
                robot.frame_positions(qs[k], ids)
                for fid in ids:
                    parent = robot.model.frames[fid].parentJoint
                    a = robot.data.oMi[parent].translation
                    b = robot.data.oMf[fid].translation
                    ax.plot(*np.stack([a, b]).T, "k-", lw=1)
                pts = np.array([robot.data.oMf[f].translation for f in ids])
                ax.scatter(*pts.T, s=4)
                ax.set_axis_off()
            ax.set_title(title, fontsize=9)
    h = fig.get_figheight()
    fig.subplots_adjust(top=1.0 - 0.75 / h, hspace=0.15, wspace=0.05)
    fig.suptitle(f"{e.hand}: mean +- scale * component" + ("" if mode == "rendered" else " (stick figure: rendering failed)"),
                 y=1.0 - 0.15 / h)
    _save(fig, path)
    return mode
