"""The browser viewer: a recorded :class:`~dextgen_ctrl.episode.Episode` in a web page, with a timeline.

``dextgen view`` (``--policy RUN``, ``--scripted --env ID`` or ``--episode FILE``) serves it
with `viser <https://viser.studio>`_: the page draws the scene with three.js in the browser,
so the machine that serves it (a headless training box) needs no display and no OpenGL, and
the camera is free (orbit, pan, zoom) in any browser that reaches the port.

How the scene gets there: every MuJoCo geom (mesh, box, sphere, capsule, ellipsoid, cylinder,
plane) becomes one viser node, a child of its body's frame at the geom's fixed local pose
(``geom_pos``, ``geom_quat``); a mesh is sent once with its vertices in the geom frame (as
MuJoCo's compiler leaves them). A frame of the episode then only moves the bodies: the body
poses come from ``mj_kinematics`` on the recorded ``qpos`` (computed for all frames at start),
so playing and scrubbing never step the simulator. Geom groups 0-2 are shown, as MuJoCo's own
viewer does by default; the collision geoms of groups 3-5 behind a checkbox. Colours are the
geom's or its material's ``rgba``; textures are not carried over. The light is set here, not
left to viser's default environment map (whose image-based light washed the white Panda and the
table out to white in headless Chromium): an ambient light and the scene's key and fill lights.

Drawn beside the bodies: the goal (a translucent green sphere of the success radius, with
axes on Orient tasks), the palm target (an orange dot, joined to the palm site by a line)
and the contacts (red points, with their normals as short segments). The GUI panel has the
timeline (a frame slider that scrubs, play/pause, speed, loop) and a readout of the frame.

The viewer counts what its clients did (:attr:`EpisodeViewer.stats`): how many connected,
how many canvases reported a camera (the page's 3D view is up), how many frames were shown.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from .episode import Episode
from .rotations import matrix_from_rot6d, matrix_to_quat

__all__ = ["EpisodeViewer", "ViewerStats", "geom_node_kind", "VISIBLE_GROUPS", "PLANE_HALF_SIZE"]

#: the geom groups shown at start (MuJoCo's viewer default); the others are collision geoms here
VISIBLE_GROUPS = (0, 1, 2)
#: half the side (m) drawn for a plane of infinite extent (a MuJoCo size of 0)
PLANE_HALF_SIZE = 2.0
#: the drawn markers' colours (RGB 0-255)
GOAL_RGB, TARGET_RGB, CONTACT_RGB = (30, 200, 60), (255, 140, 0), (220, 20, 20)
CONTACT_NORMAL_LENGTH = 0.03  # m

_G = mujoco.mjtGeom
_KINDS = {_G.mjGEOM_PLANE: "plane", _G.mjGEOM_SPHERE: "sphere", _G.mjGEOM_CAPSULE: "capsule",
          _G.mjGEOM_ELLIPSOID: "ellipsoid", _G.mjGEOM_CYLINDER: "cylinder", _G.mjGEOM_BOX: "box",
          _G.mjGEOM_MESH: "mesh"}


def geom_node_kind(model: mujoco.MjModel, geom: int) -> str | None:
    """What the viewer draws geom ``geom`` as (``box``, ``sphere``, ``capsule``, ...), or
    ``None`` for a type it does not draw (height fields, SDFs) or a fully transparent geom."""
    if _geom_rgba(model, geom)[3] <= 0.0:
        return None
    return _KINDS.get(int(model.geom_type[geom]))


def _geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    mat = int(model.geom_matid[geom])
    return np.asarray(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom], np.float64)


@dataclass
class ViewerStats:
    """What the viewer's clients did: connections so far, those connected now, the canvases that
    reported their camera (the page's 3D view is running), and the frames shown (each a
    scene update sent to the clients)."""

    clients_seen: int = 0
    clients_connected: int = 0
    canvases: int = 0
    frames_shown: int = 0
    frame: int = 0
    #: frames_shown when the last client connected (a frame shown after it reached that client)
    frames_shown_at_connect: int = 0


class EpisodeViewer:
    """A viser server that shows ``episode`` on ``model`` and plays it.

    ``host``/``port``: where it listens (port ``0``: a free one; :attr:`url` says which).
    ``title``: the first line of the GUI panel. ``camera``: the scene camera (``front``,
    ``side``, ``close`` on DextGen scenes) the page's view starts from; ``None``: ``front``, or a
    view of the whole model on a scene without one (its cameras may be on the robot). ``frame``: the frame shown first
    (negative: from the end); ``play``: whether :meth:`run` starts playing from it. :meth:`run`
    plays until stopped; the scene can also be driven frame by frame with :meth:`show`.
    """

    def __init__(self, model: mujoco.MjModel, episode: Episode, *, host: str = "127.0.0.1", port: int = 8080,
                 title: str | None = None, camera: str | None = None, frame: int = 0, play: bool = True) -> None:
        import viser

        if model.nq != episode.qpos.shape[1]:
            raise ValueError(f"episode of {episode.env_id}: qpos has {episode.qpos.shape[1]} values per frame, "
                             f"the model's nq is {model.nq}")
        self.model, self.episode = model, episode
        n = episode.n_frames
        start = frame if frame >= 0 else n + frame
        if not 0 <= start < n:
            raise ValueError(f"frame {frame}: the episode has frames 0..{n - 1} (or -1..-{n} from the end)")
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, c) or f"camera{c}" for c in range(model.ncam)]
        if camera is not None and camera not in names:
            raise ValueError(f"camera {camera!r}: not a camera of this scene (it has {', '.join(names) or 'none'})")
        if camera is None and "front" in names:
            camera = "front"
        self.title = title or episode.env_id
        self._lock = threading.RLock()
        self.stats = ViewerStats()
        self._canvas_ids: set[int] = set()
        self._poses, self._palm = _frame_poses(model, episode.qpos)
        with contextlib.redirect_stdout(io.StringIO()):  # (viser's banner: the caller prints the URL)
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        try:
            self.server.on_client_connect(self._on_connect)
            self.server.on_client_disconnect(self._on_disconnect)
            self._set_initial_camera(camera)
            self._set_lights()
            self.bodies: dict[int, Any] = {}
            self.geoms: dict[int, tuple[str, Any]] = {}
            self._add_geoms()
            self._add_markers()
            self._add_gui(play)
            self.seek(start)
        except BaseException:
            self.close()  # (no server left holding the port)
            raise

    # ------------------------------------------------------------------ server facts

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}/"

    @property
    def n_frames(self) -> int:
        return self.episode.n_frames

    def _on_connect(self, client) -> None:
        with self._lock:
            self.stats.clients_seen += 1
            self.stats.clients_connected = len(self.server.get_clients())
            self.stats.frames_shown_at_connect = self.stats.frames_shown

        @client.camera.on_update
        def _(camera) -> None:
            with self._lock:
                self._canvas_ids.add(client.client_id)
                self.stats.canvases = len(self._canvas_ids)

    def _on_disconnect(self, client) -> None:
        with self._lock:
            self.stats.clients_connected = len(self.server.get_clients())

    def close(self) -> None:
        """Stop the server (its threads and port), without viser's goodbye line."""
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    # ------------------------------------------------------------------ the scene

    def report(self) -> dict[str, Any]:
        """What the server holds and its clients did: the url, the frames, the bodies and the
        drawn geoms (by kind), the frame shown and the :class:`ViewerStats`."""
        kinds: dict[str, int] = {}
        for kind, handle in self.geoms.values():
            if handle.visible:
                kinds[kind] = kinds.get(kind, 0) + 1
        with self._lock:
            st = self.stats
            return {"url": self.url, "env_id": self.episode.env_id, "source": self.episode.source,
                    "frames": self.n_frames, "frame": st.frame, "bodies": self.body_names,
                    "geoms_shown": sum(kinds.values()), "geoms_by_kind": kinds,
                    "clients_seen": st.clients_seen, "canvases": st.canvases, "frames_shown": st.frames_shown,
                    "frames_shown_since_connect": st.frames_shown - st.frames_shown_at_connect
                    if st.clients_seen else 0}

    @property
    def body_names(self) -> list[str]:
        """The model's body names in id order (the scene's ``/bodies/b<id>`` frames)."""
        return [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
                for b in range(self.model.nbody)]

    def _set_lights(self) -> None:
        scene = self.server.scene
        scene.configure_environment_map(None)
        scene.configure_default_lights(False)
        scene.add_light_ambient("/lights/ambient", intensity=0.6)
        scene.add_light_directional("/lights/key", intensity=2.0, position=(0.5, -0.5, 1.5), cast_shadow=False)
        scene.add_light_directional("/lights/fill", intensity=0.8, position=(-0.5, 0.5, 1.5), cast_shadow=False)

    def _set_initial_camera(self, name: str | None) -> None:
        """Start where the scene camera ``name`` (as ``dextgen render --camera``) looks from;
        with ``None`` from the front left, above the model's centre
        at about its extent (``model.stat``)."""
        m, ic = self.model, self.server.initial_camera
        if name is None:
            center, extent = np.asarray(m.stat.center, np.float64), float(m.stat.extent)
            ic.position = center + extent * np.array([0.6, -0.6, 0.5])
            ic.look_at = center
            return
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, name)
        d = mujoco.MjData(m)
        d.qpos[:] = self.episode.qpos[0]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        pos, forward = d.cam_xpos[cam].copy(), -d.cam_xmat[cam].reshape(3, 3)[:, 2]
        ic.position = pos
        ic.look_at = pos + 1.0 * forward
        ic.fov = float(np.deg2rad(m.cam_fovy[cam]))

    def _add_geoms(self) -> None:
        m, scene = self.model, self.server.scene
        for b in range(m.nbody):
            self.bodies[b] = scene.add_frame(f"/bodies/b{b}", show_axes=False)
        for g in range(m.ngeom):
            kind = geom_node_kind(m, g)
            if kind is None:
                continue
            name = f"/bodies/b{int(m.geom_bodyid[g])}/g{g}"
            handle = _add_geom(scene, name, m, g, kind)
            handle.visible = int(m.geom_group[g]) in VISIBLE_GROUPS
            self.geoms[g] = (kind, handle)

    def _add_markers(self) -> None:
        scene, ep = self.server.scene, self.episode
        self.goal = scene.add_icosphere("/markers/goal", radius=ep.distance_threshold, color=GOAL_RGB, opacity=0.35,
                                        subdivisions=3, cast_shadow=False, receive_shadow=False)
        self.goal_axes = scene.add_frame("/markers/goal/axes", axes_length=0.08, axes_radius=0.004,
                                         visible=ep.desired_goal.shape[1] >= 9)
        self.target = scene.add_icosphere("/markers/palm_target", radius=0.01, color=TARGET_RGB, cast_shadow=False)
        self.target_line = scene.add_line_segments("/markers/palm_to_target", np.zeros((1, 2, 3)), TARGET_RGB,
                                                   thickness=0.003)
        self.contact_points = scene.add_point_cloud("/markers/contacts", np.zeros((1, 3)), CONTACT_RGB,
                                                    point_size=0.012, point_shape="circle", precision="float32")
        self.contact_normals = scene.add_line_segments("/markers/contact_normals", np.zeros((1, 2, 3)), CONTACT_RGB,
                                                       thickness=0.002)

    def _add_gui(self, play: bool) -> None:
        gui, ep = self.server.gui, self.episode
        final = "reached" if ep.is_success[-1] else "not reached"
        gui.add_markdown(f"**{self.title}**  \n{ep.source or 'episode'} · seed {ep.seed} · "
                         f"{ep.n_frames - 1} steps · goal {final}")
        self.slider = gui.add_slider("frame", min=0, max=max(ep.n_frames - 1, 1), step=1, initial_value=0)
        self.playing = gui.add_checkbox("play", initial_value=bool(play))
        self.speed = gui.add_dropdown("speed", ("0.25", "0.5", "1", "2"), initial_value="1")
        self.loop = gui.add_checkbox("loop", initial_value=True)
        self.readout = gui.add_markdown("")
        with gui.add_folder("show"):
            self.show_goal = gui.add_checkbox("goal", initial_value=True)
            self.show_target = gui.add_checkbox("palm target", initial_value=True)
            self.show_contacts = gui.add_checkbox("contacts", initial_value=True)
            self.show_collision = gui.add_checkbox("collision geoms", initial_value=False)

        @self.slider.on_update
        def _(event) -> None:
            if event.client is not None:  # a person scrubs: stop playing under their hand
                self.playing.value = False
            self.show(int(self.slider.value))

        for box in (self.show_goal, self.show_target, self.show_contacts):
            box.on_update(lambda _e: self.show(self.stats.frame))

        @self.show_collision.on_update
        def _(_event) -> None:
            for g, (_kind, handle) in self.geoms.items():
                handle.visible = (int(self.model.geom_group[g]) in VISIBLE_GROUPS) or self.show_collision.value

    # ------------------------------------------------------------------ frames

    def show(self, k: int) -> None:
        """Draw frame ``k`` (clipped to the episode): the bodies, the markers and the readout;
        the slider stays where it is (:meth:`seek` moves both)."""
        k = int(np.clip(k, 0, self.n_frames - 1))
        ep = self.episode
        with self._lock, self.server.atomic():
            pos, quat = self._poses[k]
            for b, frame in self.bodies.items():
                frame.position, frame.wxyz = pos[b], quat[b]
            g = ep.desired_goal[k]
            self.goal.position = g[:3]
            if g.shape[0] >= 9:
                self.goal.wxyz = matrix_to_quat(matrix_from_rot6d(g[3:9]))
            self.goal.visible = self.show_goal.value
            tgt = ep.palm_target[k]
            has_target = bool(np.isfinite(tgt).all())  # (NaN: the env has none)
            if has_target:
                self.target.position = tgt
                if self._palm is not None:
                    self.target_line.points = np.array([[self._palm[k], tgt]])
            self.target.visible = has_target and self.show_target.value
            self.target_line.visible = self.target.visible and self._palm is not None
            rows = ep.contacts(k)
            n = rows.stop - rows.start
            if n:
                p = ep.contact_pos[rows]
                self.contact_points.points = p.astype(np.float32)
                self.contact_points.colors = np.tile(np.array(CONTACT_RGB, np.uint8), (n, 1))
                self.contact_normals.points = np.stack([p, p + CONTACT_NORMAL_LENGTH * ep.contact_normal[rows]], 1)
                self.contact_normals.colors = np.tile(np.array(CONTACT_RGB, np.uint8), (n, 2, 1))
            self.contact_points.visible = self.contact_normals.visible = bool(n) and self.show_contacts.value
            self.readout.content = (f"t = {ep.time[k] - ep.time[0]:.2f} s · frame {k} / {self.n_frames - 1}  \n"
                                    f"contacts {n} · reward {ep.reward[k] + 0.0:g} · "
                                    f"success {'yes' if ep.is_success[k] else 'no'}")
            self.stats.frame = k
            self.stats.frames_shown += 1

    def seek(self, k: int) -> None:
        """Move the timeline to frame ``k``: the slider, and through its callback the scene."""
        k = int(np.clip(k, 0, self.n_frames - 1))
        if int(self.slider.value) == k:
            self.show(k)
        else:
            self.slider.value = k

    def advance(self) -> bool:
        """Show the next frame when playing (wrapping when looping); ``False`` at a stop."""
        if not self.playing.value:
            return False
        k = self.stats.frame + 1
        if k >= self.n_frames:
            if not self.loop.value:
                self.playing.value = False
                return False
            k = 0
        self.seek(k)
        return True

    def run(self, stop: threading.Event | None = None, max_seconds: float | None = None) -> None:
        """Play in real time (one frame per ``episode.dt`` divided by the speed) until ``stop``
        is set or ``max_seconds`` pass; a KeyboardInterrupt goes to the caller."""
        stop = stop or threading.Event()
        t_end = None if max_seconds is None else time.monotonic() + max_seconds
        while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
            self.advance()
            stop.wait(self.episode.dt / float(self.speed.value))


def _frame_poses(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]],
                                                                    np.ndarray | None]:
    """Per frame, the world pose of every body (``xpos (nbody, 3)``, ``xquat (nbody, 4)`` wxyz)
    from ``mj_kinematics`` on the frame's ``qpos``, and the palm site's position (``(F, 3)``;
    ``None`` when the scene has no ``palm`` site)."""
    d = mujoco.MjData(model)
    palm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "palm")
    poses, palm_pos = [], np.zeros((len(qpos), 3))
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        poses.append((d.xpos.copy(), d.xquat.copy()))
        if palm >= 0:
            palm_pos[k] = d.site_xpos[palm]
    return poses, (palm_pos if palm >= 0 else None)


def _add_geom(scene, name: str, m: mujoco.MjModel, g: int, kind: str):
    """One viser node for geom ``g`` at its local pose in its body (see the module docstring)."""
    rgba = _geom_rgba(m, g)
    color = tuple(int(round(255 * c)) for c in np.clip(rgba[:3], 0, 1))
    common = dict(color=color, opacity=None if rgba[3] >= 1.0 else float(rgba[3]),
                  position=m.geom_pos[g].copy(), wxyz=m.geom_quat[g].copy())
    size = m.geom_size[g]
    if kind == "box":
        return scene.add_box(name, dimensions=2.0 * size, **common)
    if kind == "sphere":
        return scene.add_icosphere(name, radius=float(size[0]), subdivisions=3, **common)
    if kind == "ellipsoid":
        return scene.add_icosphere(name, radius=1.0, subdivisions=3, scale=tuple(float(s) for s in size), **common)
    if kind == "cylinder":
        return scene.add_cylinder(name, radius=float(size[0]), height=2.0 * float(size[1]), **common)
    if kind == "capsule":
        import trimesh

        cap = trimesh.creation.capsule(height=2.0 * float(size[1]), radius=float(size[0]), count=[16, 16])
        return scene.add_mesh_simple(name, np.asarray(cap.vertices, np.float32), np.asarray(cap.faces, np.uint32),
                                     **common)
    if kind == "plane":
        hx, hy = (float(s) if s > 0 else PLANE_HALF_SIZE for s in size[:2])
        verts = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], np.float32)
        faces = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
        return scene.add_mesh_simple(name, verts, faces, side="double", cast_shadow=False, **common)
    if kind == "mesh":
        mid = int(m.geom_dataid[g])
        v0, nv = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        f0, nf = int(m.mesh_faceadr[mid]), int(m.mesh_facenum[mid])
        return scene.add_mesh_simple(name, m.mesh_vert[v0:v0 + nv].astype(np.float32),
                                     m.mesh_face[f0:f0 + nf].astype(np.uint32), **common)
    raise AssertionError(kind)
