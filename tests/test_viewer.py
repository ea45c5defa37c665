"""The browser viewer (``dextgen view``): the episode file, the timeline, and the page in a real browser.

The episode is the committed cube policy's lift (``docs/results/parallel_jaw_cube_s0``, seed 4:
a goal 0.26 m above the table). The browser tests load the page in headless Chromium; they skip
when there is none (under CI, where ``make setup`` installs it, the conftest turns that skip into
a failure).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from dextgen import view_cli
from dextgen_ctrl.browser import CHROMIUM_NAMES, find_chromium, screenshot_page
from dextgen_ctrl.episode import EPISODE_FORMAT_VERSION, episode_model, load_episode, record_episode, save_episode
from dextgen_ctrl.viewer import EpisodeViewer

RUN = Path(__file__).parents[1] / "docs" / "results" / "parallel_jaw_cube_s0"
SEED = 4
REST_Z = 0.025  # the cube's centre resting on the table (m)

_OVERRIDE = os.environ.get("DEXTGEN_CHROMIUM")
needs_chromium = pytest.mark.skipif(
    find_chromium() is None,
    reason=(f"no Chromium: $DEXTGEN_CHROMIUM={_OVERRIDE!r} is not an executable" if _OVERRIDE else
            f"no Chromium: none of {', '.join(CHROMIUM_NAMES)} on PATH and $DEXTGEN_CHROMIUM unset "
            "(apt-get install chromium)"))


@pytest.fixture(scope="module")
def lift(tmp_path_factory):
    """The cube policy's episode, recorded once, and its file."""
    from policies.evaluate import load_policy

    policy = load_policy(RUN)
    env = policy.make_env()
    try:
        ep = record_episode(env, policy.act, seed=SEED, env_id=policy.env_id, env_kwargs=policy.env_kwargs,
                            source=f"policy {RUN.name}", max_steps=policy.episode_length or None)
    finally:
        env.close()
    path = save_episode(tmp_path_factory.mktemp("episode") / "cube.npz", ep)
    return ep, path


def _object_z(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """The object body's height per frame, by forward kinematics on ``qpos`` (no physics step)."""
    d = mujoco.MjData(model)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    z = []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        z.append(d.xpos[b, 2])
    return np.array(z)


# ---------------------------------------------------------------- the episode file (no browser)

def test_episode_file_round_trip_replays_the_lift_without_the_simulator(lift):
    ep, path = lift
    back = load_episode(path)
    np.testing.assert_array_equal(back.qpos, ep.qpos)  # bit for bit
    for k in ("time", "desired_goal", "palm_target", "is_success", "reward", "contact_pos", "contact_normal",
              "contact_force", "contact_geom", "contact_start"):
        np.testing.assert_array_equal(getattr(back, k), getattr(ep, k), err_msg=k)
    assert (back.env_id, back.env_kwargs, back.seed, back.dt, back.body_names) == \
           (ep.env_id, ep.env_kwargs, ep.seed, ep.dt, ep.body_names)
    assert back.n_frames == 51 and back.is_success[-1]
    assert back.contact_start[-1] > 0  # the jaws' and the table's contacts were recorded
    model = episode_model(back)  # the scene from the env id alone
    z = _object_z(model, back.qpos)
    assert z[0] == pytest.approx(REST_Z, abs=2e-3)
    assert z[-1] > REST_Z + 0.2 and z[-1] == pytest.approx(back.desired_goal[-1, 2], abs=back.distance_threshold)


def test_bad_episode_files_are_refused_by_name(lift, tmp_path):
    ep, path = lift
    with np.load(path) as f:
        fields = {k: f[k] for k in f.files}

    def write(name: str, **change) -> Path:
        out = tmp_path / name
        kept = {k: v for k, v in {**fields, **change}.items() if v is not None}
        np.savez(out, **kept)
        return out

    with pytest.raises(ValueError, match=r"cube_no\.npz.*field\(s\) qpos missing"):
        load_episode(write("cube_no.npz", qpos=None))
    with pytest.raises(ValueError, match=f"'format_version' is 99, expected {EPISODE_FORMAT_VERSION}"):
        load_episode(write("v99.npz", format_version=np.array(99)))
    with pytest.raises(ValueError, match=r"'qpos' expected shape \(frames >= 1, nq = \d+\)"):
        load_episode(write("short.npz", qpos=fields["qpos"][:, :-1]))
    nan = fields["qpos"].copy()
    nan[7, 0] = np.nan
    with pytest.raises(ValueError, match=r"'qpos' has non-finite values \(first at row 7\)"):
        load_episode(write("nan.npz", qpos=nan))
    with pytest.raises(ValueError, match="no such file"):
        load_episode(tmp_path / "absent.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="not an episode file"):
        load_episode(tmp_path / "text.npz")
    renamed = json.loads(str(fields["body_names"]))
    renamed[-1] = "mug"
    stale = load_episode(write("stale.npz", body_names=np.array(json.dumps(renamed))))
    with pytest.raises(ValueError, match="body 13 'mug'; its scene now has 'object' there: record the episode again"):
        episode_model(stale)


def test_the_cli_writes_a_file_and_refuses_to_overwrite_it(tmp_path, capsys):
    out = tmp_path / "scripted.npz"
    argv = ["--scripted", "--env", "DextGen/ParallelJawCube-v2", "--max-steps", "5", "--record", str(out),
            "--no-serve", "--json"]
    assert view_cli.main(argv) == 0
    rep = json.loads(capsys.readouterr().out)
    assert (rep["source"], rep["frames"], rep["record"]) == ("scripted", 6, str(out))
    assert load_episode(out).n_frames == 6
    with pytest.raises(SystemExit):
        view_cli.main(argv)
    assert "exists; pass --force" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        view_cli.main(["--episode", str(out), "--env", "DextGen/ParallelJawCube-v2"])
    assert "--episode replays a recorded episode: leave out --env" in capsys.readouterr().err


# ---------------------------------------------------------------- the timeline (server only)

def test_the_timeline_moves_the_bodies_to_each_frames_kinematics(lift):
    ep, path = lift
    ep = load_episode(path)
    model = episode_model(ep)
    viewer = EpisodeViewer(model, ep, port=0, play=False)
    try:
        obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
        d = mujoco.MjData(model)
        for k in (0, 20, ep.n_frames - 1):
            viewer.seek(k)
            d.qpos[:] = ep.qpos[k]
            mujoco.mj_kinematics(model, d)
            assert viewer.stats.frame == k and int(viewer.slider.value) == k
            np.testing.assert_allclose(viewer.bodies[obj].position, d.xpos[obj], atol=1e-6)
            np.testing.assert_allclose(viewer.goal.position, ep.desired_goal[k, :3], atol=1e-6)
            n = ep.contacts(k).stop - ep.contacts(k).start
            assert viewer.contact_points.visible == (n > 0)
        assert not viewer.advance()  # paused: stays
        viewer.playing.value = True
        assert viewer.advance() and viewer.stats.frame == 0  # looped from the last frame
        viewer.seek(ep.n_frames - 1)
        viewer.loop.value = False
        assert not viewer.advance() and not viewer.playing.value  # the end stops the play
        rep = viewer.report()
        assert rep["frames"] == 51 and "object" in rep["bodies"] and "hand/panda_hand" in rep["bodies"]
        assert rep["geoms_by_kind"]["mesh"] > 10  # the Panda's visual meshes
        with pytest.raises(ValueError, match="camera 'top': not a camera of this scene"):
            EpisodeViewer(model, ep, port=0, camera="top")
        with pytest.raises(ValueError, match=r"frame 51: the episode has frames 0\.\.50"):
            EpisodeViewer(model, ep, port=0, frame=51)
    finally:
        viewer.close()


# ---------------------------------------------------------------- the page in headless Chromium

def _red_rows(png: Path) -> np.ndarray:
    """The image rows of the cube's red (as lit), a mask's row indices."""
    rgb = iio.imread(png)[..., :3].astype(int)
    red = (rgb[..., 0] > 150) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)
    return np.argwhere(red)[:, 0]


@needs_chromium
def test_the_page_shows_the_lift_in_headless_chromium(lift, tmp_path):
    """Two pictures of the same page: the first frame and, after the timeline moved, the last;
    the cube's pixels rise, and the page's panel reads the server's frame."""
    _, path = lift
    ep = load_episode(path)
    viewer = EpisodeViewer(episode_model(ep), ep, port=0, play=False, title="cube lift")
    try:
        viewer.show_contacts.value = False  # (their red dots would count as the cube's)
        shots = []
        for k in (0, ep.n_frames - 1):
            viewer.seek(k)
            seen = viewer.stats.canvases
            page = screenshot_page(viewer.url, tmp_path / f"frame{k}.png", width=960, height=600,
                                   ready=lambda: viewer.stats.canvases > seen, settle=1.0,
                                   script=view_cli.HIDE_SOFTWARE_GL_NOTICE)
            assert page.canvas and "cube lift" in page.text
            assert f"frame {k} / {ep.n_frames - 1}" in page.text  # the server's readout reached the page
            assert iio.imread(page.png).shape[:2] == (600, 960)
            shots.append(_red_rows(page.png))
        assert viewer.stats.clients_seen == 2 and viewer.stats.canvases == 2
    finally:
        viewer.close()
    first, last = shots
    assert len(first) > 100 and len(last) > 100, "the cube is not in the picture"
    assert np.median(last) < np.median(first) - 40  # higher up the picture: lifted


@needs_chromium
def test_dextgen_view_plays_a_recorded_file_in_headless_chromium(lift, tmp_path, capsys):
    _, path = lift
    png = tmp_path / "play.png"
    assert view_cli.main(["--episode", str(path), "--screenshot", str(png), "--seconds", "1", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["screenshot"] == str(png) and png.stat().st_size > 10_000
    assert rep["page_canvas"] and rep["page_shows_title"] and rep["canvases"] == 1
    assert rep["frames_shown_since_connect"] > 10  # played on while the page was open (1 s at 25 frames/s)
    assert len(rep["bodies"]) == 14 and rep["geoms_shown"] >= 30
    assert 0 < rep["page_load_s"] < 60
