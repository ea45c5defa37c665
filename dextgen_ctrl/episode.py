"""Recorded episodes: what the browser viewer plays, kept as a file that replays without physics.

An :class:`Episode` holds, per frame (the reset, then one frame per 0.04 s env step), the
simulator's ``qpos`` and what the viewer draws beside the bodies: the desired goal, the palm
target (the commanded palm position of the step; NaN on an env that has none, such as
Gymnasium-Robotics' Fetch) and the contacts (position, normal, normal force, the two geoms). With the env's Gymnasium id and keyword arguments, that is enough to
rebuild every body pose later by forward kinematics (``mj_kinematics``) on the recorded
``qpos``: replaying needs neither the policy nor a simulator step.

>>> ep = record_episode(env, act, seed=0, env_id="DextGen/ParallelJawCube-v2")
>>> save_episode("cube.npz", ep)                      # dextgen view ... --record cube.npz
>>> ep = load_episode("cube.npz")                     # dextgen view --episode cube.npz
>>> model = episode_model(ep)                         # the env's MjModel, for the poses

File format (``.npz``, no pickles, ``format_version`` 1): ``env_id`` and ``env_kwargs`` (a
JSON object) as strings; ``source`` (what drove it: ``policy RUN``, ``scripted``); ``seed``;
``dt`` (s per frame); ``distance_threshold`` (m, the goal's success radius); arrays
``qpos (F, nq)``, ``time (F,)``, ``desired_goal (F, G)``, ``palm_target (F, 3)`` (NaN rows: none),
``is_success (F,)``, ``reward (F,)`` (0 at the reset frame), and the contacts of all frames
stacked, ``contact_pos (C, 3)``, ``contact_normal (C, 3)``, ``contact_force (C,)``,
``contact_geom (C, 2)``, frame ``k`` owning rows ``contact_start[k]:contact_start[k + 1]``
(``contact_start (F + 1,)``). ``nq``, ``ngeom`` and ``body_names`` (the model's bodies in
order) are kept to refuse a recording whose scene has changed since. The model itself is not
stored (its meshes would make a file of megabytes): :func:`episode_model` rebuilds it from the
env id, so a file replays on any machine with this package, without the policy and without a
simulator step.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np

from dextgen_common.files import atomic_write_bytes

__all__ = ["EPISODE_FORMAT_VERSION", "Episode", "record_episode", "save_episode", "load_episode",
           "episode_model", "frame_contacts", "model_body_names"]

EPISODE_FORMAT_VERSION = 1

_ARRAYS = ("qpos", "time", "desired_goal", "palm_target", "is_success", "reward",
           "contact_pos", "contact_normal", "contact_force", "contact_geom", "contact_start")
_SCALARS = ("env_id", "env_kwargs", "source", "seed", "dt", "distance_threshold", "nq", "ngeom", "body_names",
            "format_version")


@dataclass
class Episode:
    """One episode as the viewer plays it (see the module docstring for the fields)."""

    env_id: str
    env_kwargs: dict[str, Any]
    qpos: np.ndarray
    time: np.ndarray
    desired_goal: np.ndarray
    palm_target: np.ndarray
    is_success: np.ndarray
    reward: np.ndarray
    contact_pos: np.ndarray
    contact_normal: np.ndarray
    contact_force: np.ndarray
    contact_geom: np.ndarray
    contact_start: np.ndarray
    source: str = ""
    seed: int = 0
    dt: float = 0.04
    distance_threshold: float = 0.05
    nq: int = 0
    ngeom: int = 0
    body_names: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        return int(self.qpos.shape[0])

    def contacts(self, k: int) -> slice:
        """The rows of the contact arrays that belong to frame ``k``."""
        return slice(int(self.contact_start[k]), int(self.contact_start[k + 1]))


def frame_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, ...]:
    """The active contacts of ``data``: positions ``(n, 3)``, normals ``(n, 3)`` (the contact
    frame's first axis, from geom1 toward geom2), normal forces ``(n,)`` (N, from
    ``mj_contactForce``) and geom pairs ``(n, 2)``."""
    n = int(data.ncon)
    pos, normal = np.zeros((n, 3)), np.zeros((n, 3))
    force, geoms = np.zeros(n), np.zeros((n, 2), np.int32)
    f6 = np.zeros(6)
    for i in range(n):
        c = data.contact[i]
        pos[i], normal[i] = c.pos, c.frame[:3]
        geoms[i] = c.geom
        mujoco.mj_contactForce(model, data, i, f6)
        force[i] = f6[0]
    return pos, normal, force, geoms


def record_episode(env, act: Callable[[dict], Any], *, seed: int = 0, env_id: str | None = None,
                   env_kwargs: dict | None = None, source: str = "", max_steps: int | None = None) -> Episode:
    """Run one episode of ``env`` (a DextGen env made by ``gymnasium.make``) from
    ``reset(seed=seed)`` with the policy ``act(obs) -> action`` (its ``reset()`` is called
    first when it has one) and record it frame by frame. ``env_id`` and ``env_kwargs`` (default:
    the env's spec) are what :func:`episode_model` rebuilds the scene from; ``max_steps`` cuts
    the episode short (default: until the env terminates or truncates)."""
    u = env.unwrapped
    spec = getattr(env, "spec", None)
    env_id = env_id or (spec.id if spec is not None else None)
    if env_id is None:
        raise ValueError("record_episode: the env has no Gymnasium id; pass env_id=")
    if env_kwargs is None:
        env_kwargs = dict(spec.kwargs) if spec is not None else {}
    m, d = u.model, u.data
    has_target = hasattr(u, "palm_target")
    frames: dict[str, list] = {k: [] for k in ("qpos", "time", "desired_goal", "palm_target", "is_success", "reward")}
    contacts: list[tuple[np.ndarray, ...]] = []

    def keep(obs: dict, success: float, reward: float) -> None:
        frames["qpos"].append(d.qpos.copy())
        frames["time"].append(float(d.time))
        frames["desired_goal"].append(np.asarray(obs["desired_goal"], np.float64).copy())
        frames["palm_target"].append(np.asarray(u.palm_target, np.float64).copy() if has_target
                                     else np.full(3, np.nan))
        frames["is_success"].append(bool(success))
        frames["reward"].append(float(reward))
        contacts.append(frame_contacts(m, d))

    obs, info = env.reset(seed=seed)
    if hasattr(act, "reset"):
        act.reset()
    keep(obs, info.get("is_success", 0.0), 0.0)
    t, done = 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.asarray(act(obs), dtype=np.float32))
        keep(obs, info.get("is_success", 0.0), reward)
        t += 1
        done = terminated or truncated or (max_steps is not None and t >= max_steps)
    counts = np.array([len(c[0]) for c in contacts])
    return Episode(
        env_id=env_id, env_kwargs=_plain_kwargs(env_kwargs),
        qpos=np.asarray(frames["qpos"]), time=np.asarray(frames["time"]),
        desired_goal=np.asarray(frames["desired_goal"]), palm_target=np.asarray(frames["palm_target"]),
        is_success=np.asarray(frames["is_success"], bool), reward=np.asarray(frames["reward"]),
        contact_pos=np.concatenate([c[0] for c in contacts]).reshape(-1, 3),
        contact_normal=np.concatenate([c[1] for c in contacts]).reshape(-1, 3),
        contact_force=np.concatenate([c[2] for c in contacts]),
        contact_geom=np.concatenate([c[3] for c in contacts]).reshape(-1, 2).astype(np.int32),
        contact_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        source=source, seed=int(seed), dt=float(getattr(u, "dt", 0.04)),
        distance_threshold=float(getattr(u, "distance_threshold", 0.05)), nq=int(m.nq), ngeom=int(m.ngeom),
        body_names=model_body_names(m))


def model_body_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """The names of ``model``'s bodies in id order (``""`` for an unnamed one)."""
    return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(model.nbody))


def _plain_kwargs(kwargs: dict) -> dict:
    """The env keyword arguments that a file can hold (JSON), without the rendering ones that
    do not change the scene."""
    out = {k: v for k, v in kwargs.items() if k not in ("render_mode", "width", "height", "camera")}
    try:
        json.dumps(out)
    except TypeError as e:
        raise ValueError(f"env kwargs {out!r}: not JSON ({e}); an episode file keeps them as JSON") from None
    return out


def save_episode(path: str | Path, ep: Episode) -> Path:
    """Write ``ep`` to ``path`` (``.npz``, compressed, atomically)."""
    path = Path(path)
    buf = io.BytesIO()
    np.savez_compressed(
        buf, **{k: getattr(ep, k) for k in _ARRAYS},
        env_id=np.array(ep.env_id), env_kwargs=np.array(json.dumps(ep.env_kwargs, sort_keys=True)),
        source=np.array(ep.source), seed=np.array(ep.seed), dt=np.array(ep.dt),
        distance_threshold=np.array(ep.distance_threshold), nq=np.array(ep.nq), ngeom=np.array(ep.ngeom),
        body_names=np.array(json.dumps(list(ep.body_names))), format_version=np.array(EPISODE_FORMAT_VERSION))
    atomic_write_bytes(path, buf.getvalue())
    return path


def load_episode(path: str | Path) -> Episode:
    """Read an episode file written by :func:`save_episode`. A ``ValueError`` names the file
    and what does not fit: a missing field, a field of the wrong kind or shape, another
    ``format_version``, non-finite poses, offsets or geom ids out of range."""
    path = Path(path)
    where = f"episode file {path}"
    try:
        f = np.load(path, allow_pickle=False)
        if not isinstance(f, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz archive")
        with f:
            data = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:  # (not a zip, a pickle, a truncated file)
        raise ValueError(f"{where}: not an episode file (.npz of `dextgen view --record`): {e}") from None
    missing = [k for k in (*_ARRAYS, *_SCALARS) if k not in data]
    if missing:
        raise ValueError(f"{where}: field(s) {', '.join(missing)} missing; expected a file of `dextgen view --record`")
    version = _scalar(data, "format_version", int, where)
    if version != EPISODE_FORMAT_VERSION:
        raise ValueError(f"{where}: field 'format_version' is {version}, expected {EPISODE_FORMAT_VERSION} "
                         f"(a file of another version of dextgen: record the episode again)")
    kwargs = _json_field(data, "env_kwargs", dict, where)
    bodies = _json_field(data, "body_names", list, where)
    if not all(isinstance(b, str) for b in bodies):
        raise ValueError(f"{where}: field 'body_names' expected a JSON list of strings, got {bodies!r}")
    arrays = {}
    for k in _ARRAYS:
        a = data[k]
        if a.dtype.kind not in _ARRAY_KINDS[k]:
            raise ValueError(f"{where}: field {k!r} expected {_KIND_WORDS[_ARRAY_KINDS[k]]} values, got dtype {a.dtype}")
        arrays[k] = a
    ep = Episode(env_id=_scalar(data, "env_id", str, where), env_kwargs=kwargs, **arrays,
                 source=_scalar(data, "source", str, where), seed=_scalar(data, "seed", int, where),
                 dt=_scalar(data, "dt", float, where), distance_threshold=_scalar(data, "distance_threshold", float, where),
                 nq=_scalar(data, "nq", int, where), ngeom=_scalar(data, "ngeom", int, where), body_names=tuple(bodies))
    _check(ep, where)
    return ep


#: the dtype kinds each array may have (b bool, i/u integers, f floats)
_ARRAY_KINDS = {"qpos": "f", "time": "f", "desired_goal": "f", "palm_target": "f", "is_success": "b",
                "reward": "f", "contact_pos": "f", "contact_normal": "f", "contact_force": "f",
                "contact_geom": "iu", "contact_start": "iu"}
_KIND_WORDS = {"f": "float", "b": "bool", "iu": "integer"}


def _scalar(data: dict, key: str, kind: type, where: str):
    """Field ``key`` as one ``kind`` (a 0-d array in the file)."""
    a = data[key]
    ok = a.shape == () and {str: a.dtype.kind == "U", int: a.dtype.kind in "iu",
                            float: a.dtype.kind in "fiu"}[kind]
    if not ok:
        raise ValueError(f"{where}: field {key!r} expected one {kind.__name__}, got an array of dtype {a.dtype} "
                         f"and shape {a.shape}")
    return kind(a.item() if kind is not str else str(a))


def _json_field(data: dict, key: str, kind: type, where: str):
    text = _scalar(data, key, str, where)
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{where}: field {key!r} is not JSON ({e})") from None
    if not isinstance(value, kind):
        raise ValueError(f"{where}: field {key!r} expected a JSON {'object' if kind is dict else 'list'}, "
                         f"got {value!r}")
    return value


def _check(ep: Episode, where: str) -> None:
    """The fields' shapes against each other and their values' ranges."""
    n = ep.n_frames
    if ep.qpos.ndim != 2 or n < 1 or ep.qpos.shape[1] != ep.nq:
        raise ValueError(f"{where}: field 'qpos' expected shape (frames >= 1, nq = {ep.nq}), got {ep.qpos.shape}")
    want = {"time": (n,), "palm_target": (n, 3), "is_success": (n,), "reward": (n,), "contact_start": (n + 1,)}
    for k, shape in want.items():
        if getattr(ep, k).shape != shape:
            raise ValueError(f"{where}: field {k!r} expected shape {shape} (qpos has {n} frames), "
                             f"got {getattr(ep, k).shape}")
    if ep.desired_goal.ndim != 2 or ep.desired_goal.shape[0] != n or ep.desired_goal.shape[1] not in (3, 9):
        raise ValueError(f"{where}: field 'desired_goal' expected shape ({n}, 3) or ({n}, 9), "
                         f"got {ep.desired_goal.shape}")
    c = ep.contact_start
    if c[0] != 0 or np.any(np.diff(c) < 0):
        raise ValueError(f"{where}: field 'contact_start' expected non-decreasing offsets from 0, got {c.tolist()[:8]}...")
    nc = int(c[-1])
    for k, shape in {"contact_pos": (nc, 3), "contact_normal": (nc, 3), "contact_force": (nc,),
                     "contact_geom": (nc, 2)}.items():
        if getattr(ep, k).shape != shape:
            raise ValueError(f"{where}: field {k!r} expected shape {shape} (contact_start ends at {nc}), "
                             f"got {getattr(ep, k).shape}")
    for k in ("qpos", "time", "desired_goal", "palm_target", "contact_pos", "contact_normal"):
        a = getattr(ep, k)
        bad = ~np.isfinite(a)
        if k == "palm_target":  # (a row of three NaNs: the env has no palm target)
            bad &= ~np.isnan(a).all(axis=1, keepdims=True)
        if bad.any():
            frame = int(np.argwhere(bad)[0][0])
            raise ValueError(f"{where}: field {k!r} has non-finite values (first at row {frame})")
    if ep.contact_geom.size and (ep.contact_geom.min() < 0 or ep.contact_geom.max() >= ep.ngeom):
        raise ValueError(f"{where}: field 'contact_geom' expected geom ids in [0, {ep.ngeom}), "
                         f"got {int(ep.contact_geom.min())}..{int(ep.contact_geom.max())}")
    if np.any(np.diff(ep.time) < 0):
        raise ValueError(f"{where}: field 'time' expected non-decreasing times")
    for k in ("dt", "distance_threshold"):
        if not (np.isfinite(getattr(ep, k)) and getattr(ep, k) > 0):
            raise ValueError(f"{where}: field {k!r} expected a number > 0, got {getattr(ep, k)}")
    if len(ep.body_names) < 1:
        raise ValueError(f"{where}: field 'body_names' is empty")


def episode_model(ep: Episode, where: str = "episode") -> mujoco.MjModel:
    """The MjModel of the env the episode was recorded on (``gymnasium.make(env_id,
    **env_kwargs)``, then closed); refused when its ``nq`` or ``ngeom`` differ from the
    recording's (the scene changed since)."""
    import gymnasium as gym

    import dextgen_ctrl  # noqa: F401  (registers the ids)

    try:
        env = gym.make(ep.env_id, **ep.env_kwargs)
    except gym.error.Error as e:
        raise ValueError(f"{where}: env {ep.env_id!r}: {e}") from None
    try:
        model = env.unwrapped.model
    finally:
        env.close()
    if (model.nq, model.ngeom) != (ep.nq, ep.ngeom):
        raise ValueError(f"{where}: recorded on {ep.env_id} with nq {ep.nq} and ngeom {ep.ngeom}; its scene now has "
                         f"nq {model.nq} and ngeom {model.ngeom}: record the episode again")
    now = model_body_names(model)
    if now != tuple(ep.body_names):
        diff = next(i for i in range(max(len(now), len(ep.body_names)))
                    if i >= len(now) or i >= len(ep.body_names) or now[i] != ep.body_names[i])
        was = ep.body_names[diff] if diff < len(ep.body_names) else "(none)"
        has = now[diff] if diff < len(now) else "(none)"
        raise ValueError(f"{where}: recorded on {ep.env_id} with body {diff} {was!r}; its scene now has {has!r} "
                         f"there: record the episode again")
    return model
