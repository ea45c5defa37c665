"""PCA, eigengrasp files, readers, CLI and the shipped files."""

import json
import os

import numpy as np
import pytest

from dextgen.retarget_cli import main
from dextgen_ctrl.hand_maps import EigengraspFileError, hand_actuator_names
from retargeting.pca import FORMAT_VERSION, Eigengrasps, fit_pca
from retargeting.readers import read_contactpose, read_keypoints
from retargeting.human_hand import synthetic_grasps
from retargeting.robot_hand import RobotHand

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = {"format_version", "hand", "actuators", "mean", "components", "scale", "explained_variance_ratio",
        "singular_values", "n_samples", "source", "created"}


def test_pca_recovers_low_rank_data():
    rng = np.random.default_rng(0)
    basis = np.linalg.qr(rng.normal(size=(12, 3)))[0].T  # 3 orthonormal rows
    weights = rng.normal(size=(500, 3)) * np.array([0.15, 0.06, 0.015])  # (within the command range)
    mean = rng.uniform(-0.3, 0.3, size=12)
    X = mean + weights @ basis
    e = fit_pca(X, "test", [f"a{i}" for i in range(12)])
    np.testing.assert_allclose(e.mean, X.mean(axis=0))
    assert np.max(np.abs(e.mean - mean)) < 0.1
    assert e.explained_variance_ratio[:3].sum() == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(np.linalg.norm(e.components, axis=1), 1.0)
    # the first three components span the basis
    P = e.components[:3].T @ e.components[:3]
    np.testing.assert_allclose(P @ basis.T, basis.T, atol=1e-8)
    assert abs(e.components[0] @ basis[0]) == pytest.approx(1.0, abs=1e-3)
    # weights +-1 span the data
    w = (X - e.mean) @ e.components[:3].T / e.scale[:3]
    assert np.max(np.abs(w)) == pytest.approx(1.0)
    np.testing.assert_allclose(e.command(w[0]), np.clip(X[0], -1, 1), atol=1e-9)


def test_file_round_trip_and_atomic(tmp_path):
    rng = np.random.default_rng(1)
    e = fit_pca(rng.uniform(-1, 1, size=(40, 4)), "barrett", list(hand_actuator_names("barrett")), k=3,
                source={"description": "x"})
    path = tmp_path / "e.json"
    e.save(str(path))
    d = json.loads(path.read_text())
    assert set(d) == KEYS and d["format_version"] == FORMAT_VERSION
    f = Eigengrasps.load(str(path))
    np.testing.assert_allclose(f.components, e.components)
    np.testing.assert_allclose(f.scale, e.scale)
    assert f.actuators == e.actuators and f.k == 3
    assert [p.name for p in tmp_path.iterdir()] == ["e.json"]  # no temporary left over


def test_bad_files_are_refused(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Eigengrasps.load(str(p))
    good = fit_pca(np.random.default_rng(2).uniform(-1, 1, size=(10, 3)), "h", ["a", "b", "c"]).to_dict()
    good["components"] = [[1.0, 0.0]]
    with pytest.raises(ValueError, match="'components'"):
        Eigengrasps.from_dict(good)
    with pytest.raises(ValueError, match="shape"):
        fit_pca(np.zeros((10, 2)), "h", ["a", "b", "c"])


def _good_barrett() -> dict:
    X = np.random.default_rng(3).uniform(-1, 1, size=(30, 4))
    return fit_pca(X, "barrett", list(hand_actuator_names("barrett"))).to_dict()


@pytest.mark.parametrize("change, pattern", [
    ({"components": [[0.0] * 4] * 4}, r"'components': component 0 is zero"),
    ({"components": [[0.5] * 4] * 4}, r"'components': components 0 and 1 are duplicates"),
    ({"components": [[1.0, 0, 0, 0], [0.9, 0.1, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]}, r"not orthonormal"),
    ({"scale": [0.0, 1.0, 1.0, 1.0]}, r"'scale': entry 0 is 0, expected > 0"),
    ({"scale": [11.0, 1.0, 1.0, 1.0]}, r"'scale': entry 0 is 11, expected <= 10"),
    ({"mean": [0.0, 1.2, 0.0, 0.0]}, r"'mean': entry 1 is 1.2, expected within \[-1, 1\]"),
    ({"mean": [0.0, float("nan"), 0.0, 0.0]}, r"'mean' has non-finite"),
    ({"hand": "shadow"}, r"'actuators' does not match the shadow hand's actuators"),
    ({"hand": "allegro"}, r"'hand' is 'allegro', expected one of"),
    ({"actuators": ["spread", "f1_prox", "f2_prox", "thumb"]}, r"not in the hand: \['thumb'\]"),
])
def test_reader_refuses_degenerate_files(tmp_path, change, pattern):
    d = _good_barrett()
    Eigengrasps.from_dict(d)  # the unchanged file is fine
    d.update(change)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(EigengraspFileError, match=pattern) as err:
        Eigengrasps.load(str(path))
    assert str(path) in str(err.value)


def test_more_components_than_actuators_refused():
    d = _good_barrett()
    d["components"] = d["components"] + [[0.0, 0.0, 0.0, 1.0]]
    d["scale"] = d["scale"] + [1.0]
    d["explained_variance_ratio"] = d["explained_variance_ratio"] + [0.0]
    d["singular_values"] = d["singular_values"] + [0.0]
    with pytest.raises(EigengraspFileError, match=r"k = 5 components for n = 4 actuators"):
        Eigengrasps.from_dict(d, "f.json")


def test_fit_refuses_degenerate_data(tmp_path):
    names = list(hand_actuator_names("barrett"))
    with pytest.raises(ValueError, match="same command"):
        fit_pca(np.full((20, 4), 0.3), "barrett", names)
    rows = np.random.default_rng(0).uniform(-1, 1, size=(2, 4))
    with pytest.raises(ValueError, match="2 distinct grasps for k = 3"):
        fit_pca(np.repeat(rows, 10, axis=0), "barrett", names, k=3)
    with pytest.raises(ValueError, match=r"outside the normalised command range \[-1, 1\].*'f1_prox' = 1.5"):
        X = np.random.default_rng(1).uniform(-1, 1, size=(20, 4))
        X[3, 1] = 1.5
        fit_pca(X, "barrett", names)
    # and the writer refuses what the readers would
    e = fit_pca(np.random.default_rng(3).uniform(-1, 1, size=(20, 4)), "barrett", names)
    e.scale[0] = 0.0
    with pytest.raises(EigengraspFileError, match="'scale': entry 0 is 0"):
        e.save(str(tmp_path / "e.json"))
    assert not (tmp_path / "e.json").exists()


@pytest.mark.parametrize("hand", ["shadow", "barrett", "parallel_jaw"])
def test_shipped_files_match_the_scene(hand):
    e = Eigengrasps.load(os.path.join(ROOT, "robots", "eigengrasps", f"{hand}.json"))
    robot = RobotHand.from_hand(hand)
    assert e.hand == hand and list(e.actuators) == robot.actuator_names
    assert e.components.shape[1] == robot.nu
    np.testing.assert_allclose(np.linalg.norm(e.components, axis=1), 1.0, atol=1e-9)
    assert np.all(np.abs(e.mean) <= 1) and np.all(e.scale > 0)
    if hand == "shadow":  # the real one (ContactPose via sh_eigen); the synthetic one is kept beside it
        assert e.source["dataset"] == "ContactPose" and e.n_samples == 1874
        synth = Eigengrasps.load(os.path.join(ROOT, "robots", "eigengrasps", "shadow_synthetic.json"))
        assert "SYNTHETIC" in synth.source["description"] and list(synth.actuators) == robot.actuator_names


def _contactpose_tree(root):
    g = synthetic_grasps(3, seed=0).points
    for k, (p, valid) in enumerate(zip(g, (True, False, True))):
        d = root / f"full{k + 1}_use" / "mug"
        d.mkdir(parents=True)
        hands = [{"valid": False, "joints": None}, {"valid": valid, "joints": p.tolist()}]
        (d / "annotations.json").write_text(json.dumps({"hands": hands}))


def test_contactpose_reader(tmp_path):
    _contactpose_tree(tmp_path)
    ks = read_contactpose(str(tmp_path))
    assert len(ks) == 2 and ks.skipped["invalid"] == 1 and ks.points.shape == (2, 21, 3)
    bad = tmp_path / "full9_use" / "cup"
    bad.mkdir(parents=True)
    (bad / "annotations.json").write_text('{"hands": [{}, {"valid": true, "joints": [[0, 0]]}]}')
    with pytest.raises(ValueError, match=r"full9_use/cup/annotations.json: field 'hands\[1\].joints' has shape"):
        read_contactpose(str(tmp_path))
    (bad / "annotations.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_contactpose(str(tmp_path))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no ContactPose annotations"):
        read_contactpose(str(tmp_path / "empty"))


def test_array_reader(tmp_path):
    g = synthetic_grasps(4, seed=1).points
    np.save(tmp_path / "a.npy", g)
    np.savez(tmp_path / "b.npz", keypoints=g)
    assert read_keypoints(str(tmp_path / "a.npy")).points.shape == (4, 21, 3)
    assert read_keypoints(str(tmp_path / "b.npz")).points.shape == (4, 21, 3)
    np.save(tmp_path / "c.npy", g[:, :20])
    with pytest.raises(ValueError, match=r"expected \(N, 21, 3\)"):
        read_keypoints(str(tmp_path / "c.npy"))


def test_cli_synthetic_and_joints(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["synthetic", "--n", "40", "--seed", "1", "--hand", "shadow", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("kept", "rejected", "residual_mm_median", "residual_mm_p95", "ms_per_grasp", "variance_2", "variance_7"):
        assert key in s
    assert s["kept"] == 40 and s["residual_mm_median"] < 10
    for name in ("eigengrasps.json", "retargeted.npz", "covariance.png", "variance.png", "eigengrasps.png"):
        assert (out / name).is_file()
    e = Eigengrasps.load(str(out / "eigengrasps.json"))
    assert e.n_samples == 40 and "SYNTHETIC" in e.source["description"]
    out2 = tmp_path / "pca"
    assert main(["joints", str(out / "retargeted.npz"), "--hand", "shadow", "--out", str(out2), "--json", "--no-plots"]) == 0
    s2 = json.loads(capsys.readouterr().out)
    assert s2["variance_2"] == pytest.approx(s["variance_2"])


def test_cli_keypoints_and_errors(tmp_path, capsys):
    g = synthetic_grasps(12, seed=2).points
    g[0, 5] = np.nan
    np.save(tmp_path / "k.npy", g)
    assert main(["keypoints", str(tmp_path / "k.npy"), "--hand", "shadow", "--out", str(tmp_path / "o"), "--json", "--no-plots"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["kept"] == 11 and s["rejected"] == {"not_finite": 1}
    assert main(["keypoints", str(tmp_path / "missing.npy"), "--out", str(tmp_path / "o2")]) == 2
    assert "missing.npy" in capsys.readouterr().err
    assert main(["contactpose", str(tmp_path), "--out", str(tmp_path / "o3")]) == 2


def test_cli_designed_and_bench(tmp_path, capsys):
    assert main(["designed", "--hand", "barrett", "--out", str(tmp_path), "--json", "--no-plots"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["variance_7"] == pytest.approx(1.0)
    assert main(["bench", "--hand", "shadow", "--n", "20", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert b["ms_per_grasp"] > 0 and b["keypoint_err_mm_median"] < 10
