"""Hand command maps: normalisation round trips, couplings, eigengrasp projection and files."""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported)
import json
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dextgen_ctrl.hand_maps import (EigengraspFileError, HandCommandMap, eigengrasp_command, hand_couplings,
                                    load_eigengrasps)
from dextgen_ctrl.scene import load_scene

HANDS = ("parallel_jaw", "barrett", "shadow")


@lru_cache(maxsize=None)
def model_of(hand: str) -> mujoco.MjModel:
    return load_scene(hand)


@pytest.mark.parametrize("hand", HANDS)
def test_round_trip_and_ends(hand: str) -> None:
    model = model_of(hand)
    hm = HandCommandMap(model)
    assert hm.n == sum(model.actuator(a).name.startswith("hand/") for a in range(model.nu))
    rng = np.random.default_rng(0)
    cmd = rng.uniform(-1, 1, (50, hm.n))
    np.testing.assert_allclose(hm.from_ctrl(hm.to_ctrl(cmd)), cmd, atol=1e-12)
    ctrl = rng.uniform(hm.low, hm.high, (50, hm.n))
    np.testing.assert_allclose(hm.to_ctrl(hm.from_ctrl(ctrl)), ctrl, atol=1e-12)
    np.testing.assert_allclose(hm.to_ctrl(-np.ones(hm.n)), hm.low)
    np.testing.assert_allclose(hm.to_ctrl(np.ones(hm.n)), hm.high)
    np.testing.assert_allclose(hm.to_ctrl(5 * np.ones(hm.n)), hm.high)  # clipped
    data = mujoco.MjData(model)
    hm.apply(data, cmd[0])
    np.testing.assert_allclose(hm.read(data), cmd[0], atol=1e-12)
    with pytest.raises(ValueError, match="expected"):
        hm.to_ctrl(np.zeros(hm.n + 1))


def test_names_are_env_order_without_prefix() -> None:
    assert HandCommandMap(model_of("parallel_jaw")).names == ("finger_act",)
    assert HandCommandMap(model_of("barrett")).names == ("spread", "f1_prox", "f2_prox", "f3_prox")
    names = HandCommandMap(model_of("shadow")).names
    assert len(names) == 20 and names[0] == "robot0:A_WRJ1"


def test_couplings() -> None:
    pj = hand_couplings(model_of("parallel_jaw"))
    assert [c.kind for c in pj] == ["joint"] and pj[0].coefficients[1] == pytest.approx(1.0)
    br = {c.name: c for c in hand_couplings(model_of("barrett"))}
    assert br["f1_distal_coupling"].coefficients[1] == pytest.approx(1 / 3)
    sh = hand_couplings(model_of("shadow"))
    assert len(sh) == 4 and all(c.kind == "tendon" and len(c.joints) == 2 for c in sh)


@pytest.mark.parametrize("hand", ["parallel_jaw", "barrett", "shadow"])
def test_one_coupling_reader_for_the_scene_and_the_hand_alone(hand: str) -> None:
    """The scene (joints ``hand/...``) and the hand's own MJCF (the retargeter's) give the same
    couplings (the MJCF text rounds coefficients to 6 digits)."""
    from dextgen_ctrl.scene import hand_xml

    scene = hand_couplings(model_of(hand))
    alone = hand_couplings(mujoco.MjModel.from_xml_string(hand_xml(hand)), prefix="")
    assert [(c.kind, c.joints, c.range) for c in scene] == [(c.kind, c.joints, c.range) for c in alone]
    for a, b in zip(scene, alone):
        np.testing.assert_allclose(a.coefficients, b.coefficients, rtol=1e-5)


# ----------------------------------------------------------------------------- eigengrasps

ACT = ["spread", "f1_prox", "f2_prox", "f3_prox"]


def good() -> dict:
    return {"format_version": 1, "hand": "barrett", "actuators": list(ACT),
            "mean": [0.1, -0.2, 0.0, 0.3], "components": [[0.5, 0.5, 0.5, 0.5], [0.5, -0.5, 0.5, -0.5]],
            "scale": [2.0, 0.5], "explained_variance_ratio": [0.8, 0.15], "singular_values": [3.0, 1.0],
            "n_samples": 10, "source": {"kind": "test"}, "created": "2026-01-01T00:00:00+00:00"}


def write(tmp_path: Path, d: dict | str, name: str = "e.json") -> Path:
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else json.dumps(d))
    return p


def test_projection_formula() -> None:
    mean = np.array([0.1, -0.2, 0.0, 0.3])
    comps = np.array([[0.5, 0.5, 0.5, 0.5], [1.0, 0.0, 0.0, 0.0]])
    scale = np.array([2.0, 0.5])
    w = np.array([0.3, -0.4])
    expected = np.clip(mean + 0.3 * 2.0 * comps[0] - 0.4 * 0.5 * comps[1], -1, 1)
    np.testing.assert_allclose(eigengrasp_command(w, mean, comps, scale), expected)
    np.testing.assert_allclose(eigengrasp_command(w[:1], mean, comps, scale), np.clip(mean + 0.6 * comps[0], -1, 1))
    assert np.all(eigengrasp_command(np.array([10.0, 10.0]), mean, comps, scale) <= 1.0)
    batch = np.random.default_rng(0).uniform(-1, 1, (5, 2))
    out = eigengrasp_command(batch, mean, comps, scale)
    assert out.shape == (5, 4)
    np.testing.assert_allclose(out[2], eigengrasp_command(batch[2], mean, comps, scale))
    with pytest.raises(ValueError):
        eigengrasp_command(np.zeros(3), mean, comps, scale)


def test_load_good_file(tmp_path: Path) -> None:
    e = load_eigengrasps(write(tmp_path, good()), hand="barrett", actuators=ACT)
    assert e.k == 2 and e.n == 4 and e.n_samples == 10 and e.source == {"kind": "test"}
    np.testing.assert_allclose(e.command([0.0, 0.0]), [0.1, -0.2, 0.0, 0.3])
    e1 = load_eigengrasps(write(tmp_path, good()), n_eigengrasps=1)
    assert e1.k == 1
    # the model's own names work as the expected actuators
    load_eigengrasps(write(tmp_path, good()), hand="barrett", actuators=HandCommandMap(model_of("barrett")).names)


def mutate(**changes) -> dict:
    d = good()
    for k, v in changes.items():
        if v is None:
            del d[k]
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("d, kwargs, pattern", [
    (mutate(hand="shadow"), {"hand": "barrett"}, r"'hand' is 'shadow', expected 'barrett'"),
    (mutate(actuators=["spread", "f1_prox", "f2_prox", "thumb"]), {"actuators": ACT},
     r"'actuators'.*not in the hand: \['thumb'\].*missing: \['f3_prox'\]"),
    (mutate(actuators=["f1_prox", "spread", "f2_prox", "f3_prox"]), {"actuators": ACT}, r"another order"),
    (mutate(actuators=["spread", "spread", "f2_prox", "f3_prox"]), {}, r"duplicates"),
    (mutate(mean=[0.0, 0.0, 0.0]), {}, r"'mean' has shape \(3,\), expected \(4,\)"),
    (mutate(components=[[0.5, 0.5, 0.5]]), {}, r"'components' has shape \(1, 3\), expected \(k, 4\)"),
    (mutate(scale=[1.0]), {}, r"'scale' has shape \(1,\), expected \(2,\)"),
    (mutate(explained_variance_ratio=[0.1, 0.2, 0.3]), {}, r"'explained_variance_ratio' has shape"),
    (mutate(singular_values=[1.0]), {}, r"'singular_values' has shape"),
    (mutate(mean=[0.0, float("nan"), 0.0, 0.0]), {}, r"'mean' has non-finite"),
    (mutate(components=[[0.5, 0.5, 0.5, float("inf")], [1, 0, 0, 0]]), {}, r"'components' has non-finite"),
    (mutate(scale=["a", "b"]), {}, r"'scale' must be"),
    (mutate(format_version=2), {}, r"'format_version' is 2, expected 1"),
    (mutate(mean=None), {}, r"missing field\(s\) 'mean'"),
    # degenerate eigengrasps (the hand would freeze or saturate)
    (mutate(components=[[0.0, 0.0, 0.0, 0.0], [0.5, -0.5, 0.5, -0.5]]), {}, r"'components': component 0 is zero"),
    (mutate(components=[[0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5]]), {},
     r"'components': components 0 and 1 are duplicates"),
    (mutate(components=[[0.5, 0.5, 0.5, 0.5], [-0.5, -0.5, -0.5, -0.5]]), {}, r"duplicates"),
    (mutate(components=[[0.5, 0.5, 0.5, 0.5], [1.0, 0.0, 0.0, 0.0]]), {}, r"'components' is not orthonormal"),
    (mutate(components=[[0.5, 0.5, 0.5, 0.5 + 1e-5], [0.5, -0.5, 0.5, -0.5]]), {}, r"not orthonormal"),
    (mutate(components=[[0.5] * 4, [0.5, -0.5, 0.5, -0.5], [0.5, 0.5, -0.5, -0.5], [0.5, -0.5, -0.5, 0.5],
                        [1.0, 0, 0, 0]], scale=[1.0] * 5, explained_variance_ratio=[0.1] * 5, singular_values=None),
     {}, r"k = 5 components for n = 4 actuators, expected k <= n"),
    (mutate(scale=[0.0, 0.5]), {}, r"'scale': entry 0 is 0, expected > 0"),
    (mutate(scale=[2.0, -0.5]), {}, r"'scale': entry 1 is -0.5, expected > 0"),
    (mutate(scale=[20.0, 0.5]), {}, r"'scale': entry 0 is 20, expected <= 10"),
    (mutate(mean=[0.1, -1.5, 0.0, 0.3]), {}, r"'mean': entry 1 is -1.5, expected within \[-1, 1\]"),
    (mutate(scale=[float("nan"), 0.5]), {}, r"'scale' has non-finite"),
    (mutate(hand="allegro"), {}, r"'hand' is 'allegro', expected one of"),
    (mutate(hand="shadow"), {}, r"'actuators' does not match the shadow hand's actuators"),
    (mutate(actuators=["spread", "f1_prox", "f2_prox", "thumb"]), {}, r"not in the hand: \['thumb'\]"),
    (good(), {"n_eigengrasps": 3}, r"n_eigengrasps = 3, expected an integer in \[1, 2\]"),
    (good(), {"n_eigengrasps": 0}, r"n_eigengrasps = 0"),
])
def test_file_errors(tmp_path: Path, d: dict, kwargs: dict, pattern: str) -> None:
    path = write(tmp_path, d)
    with pytest.raises(EigengraspFileError, match=pattern) as err:
        load_eigengrasps(path, **kwargs)
    assert str(path) in str(err.value)


def test_not_json_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(EigengraspFileError, match="not valid JSON"):
        load_eigengrasps(write(tmp_path, "{nope"))
    with pytest.raises(EigengraspFileError, match="no such eigengrasp file"):
        load_eigengrasps(tmp_path / "absent.json")
    with pytest.raises(EigengraspFileError, match="expected a JSON object"):
        load_eigengrasps(write(tmp_path, "[1, 2]"))


def test_shipped_eigengrasp_files_load() -> None:
    files = sorted((Path(__file__).resolve().parents[1] / "robots" / "eigengrasps").glob("*.json"))
    assert files
    for f in files:
        e = load_eigengrasps(f)
        load_eigengrasps(f, hand=e.hand, actuators=HandCommandMap(model_of(e.hand)).names)


def test_env_refuses_zero_components(tmp_path: Path) -> None:
    """gym.make with an eigengrasp file of zero components: a clear error, not a frozen hand."""
    import gymnasium as gym

    import dextgen_ctrl.envs  # noqa: F401  (registers the ids)

    d = good()
    d["components"] = [[0.0] * 4, [0.0] * 4]
    path = write(tmp_path, d)
    with pytest.raises(EigengraspFileError, match=r"'components': component 0 is zero") as err:
        gym.make("DextGen/BarrettSphere-v2", eigengrasps=str(path), n_eigengrasps=2)
    assert str(path) in str(err.value)


# ----------------------------------------------------------------------------- the one map to ctrl


@pytest.mark.parametrize("hand", HANDS)
def test_actuator_map_per_actuator_and_eigengrasps(hand: str) -> None:
    """The scene's per-actuator map and its eigengrasp version (the env's hand command), and the
    packed form the compiled step reads."""
    from dextgen_ctrl.hand_maps import ActuatorMap, default_eigengrasp_file, hand_actuator_map

    model = model_of(hand)
    cmd = HandCommandMap(model)
    rng = np.random.default_rng(2)
    u = rng.uniform(-1.5, 1.5, (20, cmd.n))
    amap = hand_actuator_map(model, hand)
    assert amap.eigengrasps is None and amap.n_inputs == cmd.n
    np.testing.assert_array_equal(amap.to_ctrl(u), cmd.low + (np.clip(u, -1, 1) + 1) * 0.5 * (cmd.high - cmd.low))
    np.testing.assert_array_equal(amap.to_ctrl(u, clip=False), cmd.low + 0.5 * (u + 1) * (cmd.high - cmd.low))
    np.testing.assert_allclose(amap.from_ctrl(amap.to_ctrl(u, clip=False)), u, atol=1e-12)
    path = default_eigengrasp_file(hand)
    assert path.parent.name == "eigengrasps" and path.parent.parent.name == "robots"
    eg_map = hand_actuator_map(model, hand, n_eigengrasps=1)
    eg = load_eigengrasps(path, hand, cmd.names, 1)
    assert eg_map.n_inputs == 1 and eg_map.eigengrasps.path == str(path)
    w = rng.uniform(-1, 1, (20, 1))
    np.testing.assert_allclose(eg_map.to_ctrl(w), cmd.to_ctrl(eg.command(w)), atol=1e-12)
    packed = eg_map.packed()
    np.testing.assert_array_equal(packed[:1], eg.scale[:, None] * eg.components)
    np.testing.assert_array_equal(packed[1:], np.vstack([eg.mean, cmd.low, 0.5 * (cmd.high - cmd.low)]))
    assert isinstance(eg_map, ActuatorMap) and packed.flags.c_contiguous


def test_retargeting_normalisation_is_the_env_map() -> None:
    """RobotHand's (un)normalisation is the per-actuator map of its hand description (whose
    ctrl ranges equal the scene's to the precision of the MJCF text)."""
    from retargeting.robot_hand import RobotHand

    robot = RobotHand.from_hand("barrett")
    cmd = HandCommandMap(model_of("barrett"))
    lo, hi = robot.mj_model.actuator_ctrlrange.T
    ctrl = np.random.default_rng(3).uniform(lo, hi, (10, robot.nu))
    u = robot.normalise_ctrl(ctrl)
    np.testing.assert_array_equal(u, 2.0 * (ctrl - lo) / (hi - lo) - 1.0)
    np.testing.assert_array_equal(robot.denormalise_ctrl(u), lo + 0.5 * (u + 1.0) * (hi - lo))
    np.testing.assert_allclose(u, cmd.from_ctrl(ctrl), atol=1e-5)
