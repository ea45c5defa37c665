"""Left-hand keypoints: detected, then mirrored (--mirror) or refused with a message."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dextgen.retarget_cli import main
from retargeting.human_hand import synthetic_grasps
from retargeting.preprocess import handedness_score, left_hands, mirror_hands, open_hand_keypoints


def test_handedness_of_right_and_mirrored_hands():
    g = synthetic_grasps(60, seed=4).points
    g = np.concatenate([g, open_hand_keypoints()[None]])
    R = Rotation.random(len(g), random_state=0).as_matrix()
    moved = np.einsum("nij,nkj->nki", R, g) + np.array([0.3, -0.2, 0.5])  # any pose, anywhere
    for hands in (g, moved):
        assert np.all(handedness_score(hands) > 0.1)
        assert not left_hands(hands).any()
        assert left_hands(mirror_hands(hands)).all()
        assert np.all(handedness_score(mirror_hands(hands)) < -0.1)
    bad = g[:2].copy()
    bad[0, 2] = np.nan
    bad[1, [0, 5, 17]] = 0.0  # degenerate palm
    assert np.all(np.isnan(handedness_score(bad))) and not left_hands(bad).any()


def test_cli_refuses_or_mirrors_left_hands(tmp_path, capsys):
    right = synthetic_grasps(40, seed=5).points
    left = mirror_hands(right)
    np.save(tmp_path / "right.npy", right)
    np.save(tmp_path / "left.npy", left)
    args = ["--hand", "shadow", "--json", "--no-plots"]
    assert main(["keypoints", str(tmp_path / "left.npy"), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert "40 of 40 hands are left hands (first: left.npy:0" in err and "--mirror" in err
    assert not (tmp_path / "o").exists()
    assert main(["keypoints", str(tmp_path / "left.npy"), "--out", str(tmp_path / "m"), "--mirror", *args]) == 0
    s_left = json.loads(capsys.readouterr().out)
    assert main(["keypoints", str(tmp_path / "right.npy"), "--out", str(tmp_path / "r"), *args]) == 0
    s_right = json.loads(capsys.readouterr().out)
    assert s_left["kept"] == s_right["kept"] >= 30
    assert s_left["residual_mm_median"] == pytest.approx(s_right["residual_mm_median"], rel=1e-6)
    e = json.loads((tmp_path / "m" / "eigengrasps.json").read_text())
    assert e["source"]["mirrored_left_hands"] == 40
