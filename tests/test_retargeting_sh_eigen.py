"""The sh_eigen reader (the authors' ShadowHand fits of ContactPose), its mapping onto our
ShadowHand, the CLI, and the shipped real eigengrasp file."""

import json
import os
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from dextgen.retarget_cli import main
from retargeting.pca import Eigengrasps
from retargeting.robot_hand import RobotHand
from retargeting.sh_eigen import SH_EIGEN_NAMES, SHADOW_COLUMNS, ShadowColumnMap, read_sh_eigen

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EG = os.path.join(ROOT, "robots", "eigengrasps")
# the authors' ShadowHand fits of ContactPose, where CI and every checkout have them: shared/ beside
# the repository
DATA = str(Path(__file__).resolve().parents[2] / "shared" / "data" / "contactpose_shadow")


@lru_cache(maxsize=None)
def shadow() -> RobotHand:
    return RobotHand.from_hand("shadow")


def _inside(cmap: ShadowColumnMap, n: int, seed: int = 0) -> np.ndarray:
    """Random data rows (data order and signs) strictly inside our model's ranges."""
    rng = np.random.default_rng(seed)
    lo, hi = cmap.lower, cmap.upper
    ours = rng.uniform(lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo), size=(n, len(lo)))
    return ours * np.array([c.sign for c in cmap.columns])


def _write(folder, rows, verification):
    folder.mkdir(parents=True, exist_ok=True)
    if rows is not None:
        (folder / "sh_joints.json").write_text(json.dumps(rows))
    if verification is not None:
        (folder / "joint_verification.json").write_text(json.dumps(verification))
    return folder


def _rows(n=6, seed=1):
    X = _inside(ShadowColumnMap(shadow()), n, seed)
    order = np.random.default_rng(seed).permutation(n)  # rows out of index order, as in the real file
    return [[[0.1, 0.2, 0.3] + X[i].tolist(), 0.5, int(i)] for i in order], X


def test_column_table_covers_every_independent_joint_once():
    r = shadow()
    assert [c.name for c in SHADOW_COLUMNS] == list(SH_EIGEN_NAMES)
    joints = ["robot0:" + c.joint for c in SHADOW_COLUMNS]
    assert sorted(joints) == sorted(r.z_names) and len(set(joints)) == r.nz == 20
    # the numbering shift: spec J(n) -> our J(n-1); the coupled spec J2 (ff2) is our actuated J1
    table = {c.name: c.joint for c in SHADOW_COLUMNS}
    assert table["ff2"] == "FFJ1" and table["ff3"] == "FFJ2" and table["ff4"] == "FFJ3" and table["lf5"] == "LFJ4"
    assert table["th1"] == "THJ0" and table["th5"] == "THJ4" and table["wr2"] == "WRJ1"


def test_round_trip_named_columns_actuators_back():
    r = shadow()
    cmap = ShadowColumnMap(r)
    X = _inside(cmap, 40)
    named = {n: X[:, j] for j, n in enumerate(SH_EIGEN_NAMES)}
    m = cmap.map(named)
    assert m.clipped == {} and m.commands.shape == (40, r.nu)
    assert np.all(np.abs(m.commands) <= 1.0)
    back = cmap.from_commands(m.commands)
    assert list(back) == list(SH_EIGEN_NAMES)
    for n in SH_EIGEN_NAMES:
        np.testing.assert_allclose(back[n], named[n], atol=1e-9)
    # the coupled pair: our distal J0 follows the actuated J1 through the model's tendon
    q = r.q_from_z(m.z[0])
    i1, i0 = r.joint_names.index("robot0:FFJ1"), r.joint_names.index("robot0:FFJ0")
    assert q[i1] == pytest.approx(named["ff2"][0]) and q[i0] == pytest.approx(q[i1] * 0.00805 / 0.00705)
    # the actuator of the pair commands the middle joint: normalised ctrl of the data's ff2
    a = r.actuator_names.index("robot0:A_FFJ1")
    lo, hi = r.mj_model.actuator_ctrlrange[a]
    assert m.commands[0, a] == pytest.approx(2 * (named["ff2"][0] - lo) / (hi - lo) - 1)
    # the thumb rotation is mirrored
    a4 = r.actuator_names.index("robot0:A_THJ4")
    lo, hi = r.mj_model.actuator_ctrlrange[a4]
    assert m.commands[0, a4] == pytest.approx(2 * (-named["th5"][0] - lo) / (hi - lo) - 1)


def test_out_of_range_values_are_counted_and_clipped():
    cmap = ShadowColumnMap(shadow())
    X = _inside(cmap, 5)
    j_th1, j_lf2 = SH_EIGEN_NAMES.index("th1"), SH_EIGEN_NAMES.index("lf2")
    X[:3, j_th1] = 0.7  # the data's range [0, 1.571] is outside ours [-1.571, 0]
    X[0, j_lf2] = 1.5  # above 1.376: the coupled J0 would pass its limit
    z, counts, worst = cmap.to_z(X)
    assert counts == {"th1": 3, "lf2": 1}
    assert worst["th1"] == pytest.approx(0.7) and worst["lf2"] == pytest.approx(1.5 - cmap.upper[j_lf2])
    r = shadow()
    assert np.all(z >= r.z_lower - 1e-12) and np.all(z <= r.z_upper + 1e-12)
    assert z[0, r.z_names.index("robot0:THJ0")] == 0.0


def test_reader_keeps_verified_rows_sorted_by_index(tmp_path):
    rows, X = _rows(6)
    folder = _write(tmp_path / "d", rows, {str(i): i != 2 for i in range(6)})
    s = read_sh_eigen(str(folder))
    assert s.n_input == 6 and len(s) == 5 and dict(s.rejected) == {"unverified": 1}
    assert s.index.tolist() == [0, 1, 3, 4, 5]
    np.testing.assert_allclose(s.angles, X[[0, 1, 3, 4, 5]])
    assert main(["joints", str(folder), "--format", "sh_eigen", "--hand", "shadow", "--out", str(tmp_path / "o"),
                 "--json", "--no-plots"]) == 0
    # default: the wrist held at 0 rad (the fit leaves it unconstrained); --wrist data keeps it
    e = Eigengrasps.load(str(tmp_path / "o" / "eigengrasps.json"))
    r = shadow()
    wrist = [r.actuator_names.index(a) for a in ("robot0:A_WRJ1", "robot0:A_WRJ0")]
    np.testing.assert_allclose(e.components[:4][:, wrist], 0.0, atol=1e-9)  # 5 grasps: rank 4
    np.testing.assert_allclose(e.mean[wrist], r.actuator_commands(r.q_from_z(np.zeros(r.nz)))[wrist], atol=1e-12)
    assert e.n_samples == 5 and e.source["rejected"] == {"unverified": 1} and "held" in e.source["wrist"]
    assert main(["joints", str(folder), "--format", "sh_eigen", "--hand", "shadow", "--out", str(tmp_path / "w"),
                 "--json", "--no-plots", "--wrist", "data"]) == 0
    e = Eigengrasps.load(str(tmp_path / "w" / "eigengrasps.json"))
    assert np.max(np.abs(e.components[:4, wrist])) > 1e-3


def test_hold_replaces_columns_without_touching_the_input():
    cmap = ShadowColumnMap(shadow())
    X = _inside(cmap, 4)
    X0 = X.copy()
    z, counts, _ = cmap.to_z(X, hold={"wr2": 0.0, "wr1": 5.0})  # a held value is range-checked too
    np.testing.assert_array_equal(X, X0)
    r = shadow()
    assert np.all(z[:, r.z_names.index("robot0:WRJ1")] == 0.0) and counts == {"wr1": 4}
    with pytest.raises(ValueError, match="cannot hold unknown column 'wr3'"):
        cmap.to_z(X, hold={"wr3": 0.0})


@pytest.mark.parametrize("case, match", [
    ("no_verification", r"joint_verification.json: no such file"),
    ("no_joints", r"sh_joints.json: no such file"),
    ("short_row", r"sh_joints.json: row 1 \(index \d\): field 'theta' has 22 values, expected 23"),
    ("long_row", r"sh_joints.json: row 0 \(index \d\): field 'theta' has 24 values"),
    ("not_a_row", r"sh_joints.json: row 2: expected \[theta, cost, index\]"),
    ("nan", r"sh_joints.json: row 3 \(index \d\): field 'theta\[12\]' \(ff2\) is not finite"),
    ("inf_cost", r"sh_joints.json: row 0 \(index \d\): field 'cost' is not finite"),
    ("text", r"sh_joints.json: row 0 \(index \d\): field 'theta\[5\]': expected a number"),
    ("bad_index", r"sh_joints.json: row 0: field 'index' must be an integer"),
    ("dup_index", r"sh_joints.json: field 'index' repeats"),
    ("unknown_name", r"joint_verification.json: unknown names \['17'\]"),
    ("missing_verdict", r"joint_verification.json: field '4' missing"),
    ("non_bool", r"joint_verification.json: field '0' must be true or false"),
    ("bad_json", r"sh_joints.json: not valid JSON"),
])
def test_malformed_inputs_name_the_file_and_field(tmp_path, capsys, case, match):
    rows, _ = _rows(6)
    ver = {str(i): True for i in range(6)}
    if case == "short_row":
        rows[1][0] = rows[1][0][:-1]
    elif case == "long_row":
        rows[0][0] = rows[0][0] + [0.0]
    elif case == "not_a_row":
        rows[2] = rows[2][:2]
    elif case == "nan":
        rows[3][0][12] = float("nan")
    elif case == "inf_cost":
        rows[0][1] = float("inf")
    elif case == "text":
        rows[0][0][5] = "0.1"
    elif case == "bad_index":
        rows[0][2] = "3"
    elif case == "dup_index":
        rows[1][2] = rows[0][2]
    elif case == "unknown_name":
        ver["17"] = True
    elif case == "missing_verdict":
        del ver["4"]
    elif case == "non_bool":
        ver["0"] = 1
    folder = _write(tmp_path / case, None if case == "no_joints" else rows,
                    None if case == "no_verification" else ver)
    if case == "bad_json":
        (folder / "sh_joints.json").write_text("[[")
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        read_sh_eigen(str(folder))
    # the CLI reports the same message and exits 2, writing nothing
    out = tmp_path / f"out_{case}"
    assert main(["joints", str(folder), "--format", "sh_eigen", "--hand", "shadow", "--out", str(out), "--json"]) == 2
    assert "dextgen-retarget: error:" in capsys.readouterr().err
    assert not out.exists()


def test_named_columns_errors():
    cmap = ShadowColumnMap(shadow())
    X = _inside(cmap, 3)
    named = {n: X[:, j] for j, n in enumerate(SH_EIGEN_NAMES)}
    with pytest.raises(ValueError, match=r"grasps.json: unknown names \['ff1'\]"):
        cmap.map({**named, "ff1": X[:, 0]}, where="grasps.json")
    with pytest.raises(ValueError, match=r"field\(s\) \['lf5'\] missing"):
        cmap.map({k: v for k, v in named.items() if k != "lf5"})
    bad = dict(named, mf3=np.array([0.1, np.inf, 0.2]))
    with pytest.raises(ValueError, match=r"field 'mf3' has a non-finite value in row 1"):
        cmap.map(bad)
    with pytest.raises(ValueError, match=r"shape \(3, 19\), expected \(N, 20\)"):
        cmap.map(X[:, :19])


def test_cli_refuses_other_hands(tmp_path, capsys):
    rows, _ = _rows(4)
    folder = _write(tmp_path / "d", rows, {str(i): True for i in range(4)})
    assert main(["joints", str(folder), "--format", "sh_eigen", "--hand", "barrett", "--out", str(tmp_path / "o")]) == 2
    assert "cannot be used with --hand barrett" in capsys.readouterr().err


def test_shipped_shadow_file_is_the_real_one():
    e = Eigengrasps.load(os.path.join(EG, "shadow.json"))
    assert e.hand == "shadow" and e.n_samples == 1874
    src = e.source
    assert src["dataset"] == "ContactPose" and "sh_eigen" in src["fits"] and "MIT" in src["fits"]
    assert "ContactPose" in src["description"] and "amacati/sh_eigen" in src["description"]
    assert src["kept"] == 1874 and src["rejected"] == {"unverified": 37} and src["n_input"] == 1911
    assert "SYNTHETIC" not in src["description"]
    assert list(e.actuators) == shadow().actuator_names
    lic = open(os.path.join(EG, "LICENSE-contactpose-sh_eigen"), encoding="utf-8").read()
    assert "MIT License" in lic and "Martin Schuck" in lic
    synth = Eigengrasps.load(os.path.join(EG, "shadow_synthetic.json"))
    assert "SYNTHETIC" in synth.source["description"] and synth.n_samples == 2000


def test_default_shadow_eigengrasp_file_is_the_real_one():
    import dextgen_ctrl.envs.grasp_env as ge
    from dextgen_ctrl.hand_maps import load_eigengrasps

    path = ge.default_eigengrasp_file("shadow")
    assert os.path.samefile(path, os.path.join(EG, "shadow.json"))
    e = load_eigengrasps(path, hand="shadow", n_eigengrasps=7)
    assert e.n_samples == 1874 and e.source["dataset"] == "ContactPose"


def test_real_data_reproduces_the_shipped_file(tmp_path, capsys):
    if not os.path.isdir(DATA):
        if os.environ.get("CI") == "true":
            pytest.fail(f"the sh_eigen data is missing at {DATA} (CI has shared/ beside the repository)")
        pytest.skip(f"the sh_eigen data is not on this machine ({DATA})")
    assert main(["joints", DATA, "--format", "sh_eigen", "--hand", "shadow", "--out", str(tmp_path), "--json",
                 "--no-plots"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["kept"] == 1874 and s["rejected"] == {"unverified": 37} and s["n_input"] == 1911
    assert s["clipped"]["th1"] > 0 and "th5" not in s["clipped"] and s["wrist"] == "hold"
    # the PCA of the raw data in radians: the figures the data's README states (0.60, 0.87)
    assert s["variance_2_data_radians"] == pytest.approx(0.60, abs=0.01)
    assert s["variance_7_data_radians"] == pytest.approx(0.87, abs=0.01)
    new = Eigengrasps.load(str(tmp_path / "eigengrasps.json"))
    ship = Eigengrasps.load(os.path.join(EG, "shadow.json"))
    np.testing.assert_allclose(new.mean, ship.mean, atol=1e-12)
    # Components of zero variance (the held wrist's) are any orthonormal basis of their null space,
    # which the linear-algebra library picks (it differs between CPUs): those are compared as a
    # subspace, every other component as it is.
    live = np.asarray(ship.explained_variance_ratio) > 1e-12
    assert live.sum() == 17
    np.testing.assert_allclose(new.components[live], ship.components[live], atol=1e-9)
    null_new, null_ship = new.components[~live], ship.components[~live]
    np.testing.assert_allclose(null_new.T @ null_new, null_ship.T @ null_ship, atol=1e-9)
    assert s["variance_2"] == pytest.approx(float(np.sum(ship.explained_variance_ratio[:2])))
    assert new.source["inputs_sha256"] == ship.source["inputs_sha256"]
