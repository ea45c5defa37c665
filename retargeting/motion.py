"""Synthetic hand motions (N frames of 21 keypoints, in order) for sequence retargeting checks.

No recording of a moving hand ships with the project, so a motion is made from keyframe grasps:
each is held for a few frames, then the joints move to the next one along a smoothstep
(``3s^2 - 2s^3``), as a hand does between grasps. Every frame gets keypoint noise (a tracker's
jitter, sd ``noise`` m per coordinate) and the whole motion a camera pose that drifts slowly.

* :func:`contactpose_motion`: keyframes are ContactPose human grasps as fitted to the ShadowHand
  by the Dext-Gen authors (``sh_joints.json``, :mod:`retargeting.sh_eigen`); the keypoints are
  our ShadowHand's frames at those joints (wrist, thumb base to tip, each finger's knuckle to
  tip: the ``shadow`` correspondence, keypoint by keypoint), so the hand is ShadowHand-sized.
* :func:`synthetic_motion`: keyframes are grasps of the built-in human hand
  (:mod:`retargeting.human_hand`), no data needed (tests).

``glitches``: frame indices where the tracker "sees" another grasp for one frame (a keyframe
chosen at random): a jump in the input, which a frame-by-frame retargeting follows.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from retargeting.keypoints import N_KEYPOINTS


def _schedule(n_frames: int, n_keys: int, hold: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame: the keyframe it comes from, the one it goes to, and the blend in [0, 1]."""
    seg = n_frames / max(n_keys - 1, 1)
    t = np.arange(n_frames) / seg
    k = np.minimum(np.floor(t).astype(int), n_keys - 2)
    s = np.clip((t - k) * seg - hold, 0.0, None) / max(seg - hold, 1.0)
    s = np.clip(s, 0.0, 1.0)
    return k, k + 1, s * s * (3.0 - 2.0 * s)


def _camera(points: np.ndarray, rng: np.random.Generator, drift_rad: float) -> np.ndarray:
    """The frames seen from a camera that turns slowly (``drift_rad`` in all) and moves a little."""
    n = len(points)
    R0 = Rotation.random(random_state=int(rng.integers(2**31)))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    s = np.linspace(0.0, 1.0, n)
    Rs = Rotation.from_rotvec(np.outer(s * drift_rad, axis)) * R0
    offset = rng.uniform(-0.2, 0.2, size=3) + np.outer(s, rng.uniform(-0.05, 0.05, size=3))
    return np.einsum("nij,nkj->nki", Rs.as_matrix(), points) + offset[:, None, :]


def _finish(frames: np.ndarray, keys: np.ndarray, rng: np.random.Generator, noise: float,
            glitches: tuple[int, ...], drift_rad: float) -> np.ndarray:
    frames = frames.copy()
    for g in glitches:
        if not 0 <= g < len(frames):
            raise ValueError(f"glitch frame {g} outside the motion's {len(frames)} frames")
        frames[g] = keys[int(rng.integers(len(keys)))]
    frames = frames + rng.normal(0.0, noise, size=frames.shape)
    return _camera(frames, rng, drift_rad)


def _check(n_frames: int, n_keyframes: int, noise: float) -> None:
    if n_keyframes < 2:
        raise ValueError(f"n_keyframes: expected at least 2, got {n_keyframes}")
    if n_frames < n_keyframes:
        raise ValueError(f"n_frames: expected at least n_keyframes ({n_keyframes}), got {n_frames}")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: expected a finite distance >= 0 (m), got {noise}")


def contactpose_motion(folder: str, n_frames: int = 621, n_keyframes: int = 21, noise: float = 0.003,
                       seed: int = 0, hold: int = 8, glitches: tuple[int, ...] = (),
                       drift_rad: float = 0.5) -> np.ndarray:
    """(n_frames, 21, 3) keypoints moving between ``n_keyframes`` ContactPose grasps chosen by
    ``seed`` from the verified fits in ``folder`` (see module docstring)."""
    from retargeting.hand_files import correspondence
    from retargeting.robot_hand import RobotHand
    from retargeting.sh_eigen import WRIST_COLUMNS, ShadowColumnMap, read_sh_eigen

    _check(n_frames, n_keyframes, noise)
    rng = np.random.default_rng(seed)
    data = read_sh_eigen(folder)
    robot = RobotHand.from_hand("shadow")
    z_all, _, _ = ShadowColumnMap(robot).to_z(data.angles, where=folder, hold={n: 0.0 for n in WRIST_COLUMNS})
    pick = rng.choice(len(z_all), size=n_keyframes, replace=False)
    zk = z_all[pick]
    ids = [robot.frame_id(correspondence("shadow").link(k).frame) for k in range(N_KEYPOINTS)]
    a, b, s = _schedule(n_frames, n_keyframes, hold)
    z = (1 - s)[:, None] * zk[a] + s[:, None] * zk[b]
    frames = np.array([robot.frame_positions(robot.q_from_z(zz), ids) for zz in z])
    keys = np.array([robot.frame_positions(robot.q_from_z(zz), ids) for zz in zk])
    return _finish(frames, keys, rng, noise, glitches, drift_rad)


def synthetic_motion(n_frames: int = 200, n_keyframes: int = 8, noise: float = 0.002, seed: int = 0,
                     hold: int = 5, glitches: tuple[int, ...] = (), drift_rad: float = 0.5) -> np.ndarray:
    """(n_frames, 21, 3) keypoints of the built-in human hand moving between ``n_keyframes``
    seeded grasps of its taxonomy (see module docstring)."""
    from retargeting.human_hand import TAXONOMY, HumanHand, Posture, _clip_posture

    _check(n_frames, n_keyframes, noise)
    rng = np.random.default_rng(seed)
    names = list(TAXONOMY)
    keys_post = []
    for _ in range(n_keyframes):
        lo, hi = TAXONOMY[names[int(rng.integers(len(names)))]]
        u = rng.uniform(0.0, 1.0)
        keys_post.append(_clip_posture((1 - u) * lo.as_array() + u * hi.as_array()))
    kp = np.array(keys_post)
    hand = HumanHand().scaled(rng)
    a, b, s = _schedule(n_frames, n_keyframes, hold)
    post = (1 - s)[:, None] * kp[a] + s[:, None] * kp[b]
    frames = np.array([hand.keypoints(Posture.from_array(p)) for p in post])
    keys = np.array([hand.keypoints(Posture.from_array(p)) for p in kp])
    return _finish(frames, keys, rng, noise, glitches, drift_rad)


def main(argv: list[str] | None = None) -> int:
    """``python -m retargeting.motion --out FILE.npy``: write a motion (for ``dextgen-retarget
    keypoints FILE.npy --sequence``)."""
    import argparse

    from retargeting.files import atomic_write

    p = argparse.ArgumentParser(prog="python -m retargeting.motion", description=main.__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="the .npy file to write, (N, 21, 3) keypoints in metres")
    p.add_argument("--contactpose", metavar="FOLDER", help="keyframes from the sh_eigen fits in FOLDER "
                   "(default: the built-in synthetic hand)")
    p.add_argument("--frames", type=int, default=621)
    p.add_argument("--keyframes", type=int, default=21)
    p.add_argument("--noise-mm", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--glitch", type=int, action="append", default=[], metavar="FRAME")
    args = p.parse_args(argv)
    kw = dict(n_frames=args.frames, n_keyframes=args.keyframes, noise=args.noise_mm / 1000.0, seed=args.seed,
              glitches=tuple(args.glitch))
    pts = contactpose_motion(args.contactpose, **kw) if args.contactpose else synthetic_motion(**kw)
    atomic_write(args.out, lambda f: np.save(f, pts))
    print(f"{args.out}: {pts.shape[0]} frames")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
