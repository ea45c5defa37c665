"""A hand given only by files: ``dextgen-retarget --hand-model FILE --correspondence FILE.yaml``.

The hand is a copy of the BarrettHand's model under another name, with its fingers' bodies and
sites renamed (so only the correspondence file can say which frame is which); it must retarget
the same synthetic grasps as the built-in ``barrett`` does. Malformed correspondence files are
refused by name with nothing written.
"""

import json
import os

import numpy as np
import pytest
import yaml

from dextgen.retarget_cli import main
from dextgen_ctrl.hand_maps import load_eigengrasps
from dextgen_ctrl.scene import hand_xml
from retargeting.hand_files import correspondence
from retargeting.hand_files import builtin_path, read_correspondence, read_hand_model
from retargeting.hand_source import hand_names
from retargeting.robot_hand import RobotHand

RENAME = {"f1_": "left_", "f2_": "right_", "f3_": "thumb_"}  # finger prefixes of robots/barrett/barrett.xml


def _renamed(text: str) -> str:
    for a, b in RENAME.items():
        text = text.replace(a, b)
    return text


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """``(model, correspondence)`` paths of the renamed Barrett copy ``gripper3``."""
    d = tmp_path_factory.mktemp("gripper3")
    xml = _renamed(hand_xml("barrett")).replace('model="barrett"', 'model="gripper3"')
    assert "f1_" not in xml and "left_tip" in xml
    model = d / "gripper3.xml"
    model.write_text(xml)
    with open(builtin_path("barrett")) as f:
        table = yaml.safe_load(f)
    table["hand"] = "gripper3"
    for lk in table["links"]:
        lk["frame"] = _renamed(lk["frame"])
    corr = d / "gripper3.yaml"
    corr.write_text(yaml.safe_dump(table))
    return model, corr


def _run(capsys, args):
    rc = main(args)
    out, err = capsys.readouterr()
    return rc, out, err


def _tip_median(folder) -> float:
    z = np.load(os.path.join(folder, "retargeted.npz"))
    tips = [i for i, n in enumerate(z["link_names"]) if str(n).endswith("_tip")]
    assert len(tips) == 3
    return float(np.median(z["residuals"][:, tips]))


def test_a_hand_given_by_files_retargets_like_the_builtin(tmp_path, capsys, files):
    model, corr = files
    common = ["synthetic", "--n", "40", "--seed", "3", "--no-plots", "--json"]
    rc, out, err = _run(capsys, common + ["--hand", "barrett", "--out", str(tmp_path / "builtin")])
    assert rc == 0, err
    builtin = json.loads(out)
    rc, out, err = _run(capsys, common + ["--hand-model", str(model), "--correspondence", str(corr),
                                          "--out", str(tmp_path / "files")])
    assert rc == 0, err
    mine = json.loads(out)
    assert mine["hand"] == "gripper3" and mine["correspondence"] == str(corr)
    assert mine["kept"] >= 0.8 * builtin["kept"]
    assert _tip_median(tmp_path / "files") <= 1.5 * _tip_median(tmp_path / "builtin")
    names = tuple(RobotHand(read_hand_model(str(model))).actuator_names)
    e = load_eigengrasps(str(tmp_path / "files" / "eigengrasps.json"), actuators=names)
    assert e.hand == "gripper3" and e.source["correspondence"] == str(corr)


def test_the_builtin_hands_are_files_that_match_their_models():
    for hand in hand_names():
        robot = RobotHand.from_hand(hand)
        table = read_correspondence(builtin_path(hand), robot)  # (frames checked against the model)
        assert table == correspondence(hand) and table.hand == hand


def _bad(corr_path, tmp_path, change):
    with open(corr_path) as f:
        table = yaml.safe_load(f)
    change(table)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(table))
    return p


def _set(i, key, value):
    def change(t):
        t["links"][i][key] = value
    return change


@pytest.mark.parametrize("change, message", [
    (_set(2, "frame", "no_such_tip"), "field 'links[2].frame': unknown frame 'no_such_tip'"),
    (_set(0, "keypoint", 21), "field 'links[0].keypoint': expected a human keypoint, an integer 0..20"),
    (_set(0, "keypoint", -1), "field 'links[0].keypoint': expected a human keypoint, an integer 0..20"),
    (_set(4, "weight", -0.5), "field 'links[4].weight': expected a finite weight >= 0, got -0.5"),
    (_set(1, "role", "nail"), "field 'links[1].role': expected one of"),
    (lambda t: t["chains"].append([5, 7]), "field 'chains[3][1]': keypoint 7 has no link"),
    (lambda t: t.update(palm_site="nowhere"), "field 'palm_site': unknown frame 'nowhere'"),
    (lambda t: t.update(format_version=2), "field 'format_version': expected 1, got 2"),
    (lambda t: t.update(chain=[]), "field 'chain': unknown field"),
])
def test_a_malformed_correspondence_is_refused_by_name_with_nothing_written(tmp_path, capsys, files, change, message):
    model, corr = files
    bad = _bad(corr, tmp_path, change)
    out = tmp_path / "out"
    before = sorted(os.listdir(tmp_path))
    rc, _, err = _run(capsys, ["synthetic", "--n", "5", "--hand-model", str(model), "--correspondence", str(bad),
                               "--out", str(out), "--no-plots"])
    assert rc == 2
    assert f"{bad}: {message}" in err
    assert not out.exists() and sorted(os.listdir(tmp_path)) == before  # (no temporary folder left either)


@pytest.mark.parametrize("args, message", [
    (["--hand-model", "M"], "--hand-model needs --correspondence"),
    (["--correspondence", "C"], "--correspondence needs --hand-model"),
    (["--hand", "barrett", "--hand-model", "M", "--correspondence", "C"], "--hand barrett names a built-in hand"),
])
def test_hand_files_come_in_pairs_and_not_with_hand(tmp_path, capsys, files, args, message):
    model, corr = files
    args = [str(model) if a == "M" else str(corr) if a == "C" else a for a in args]
    rc, _, err = _run(capsys, ["synthetic", "--n", "5", "--out", str(tmp_path / "o"), *args])
    assert rc == 2 and message in err
    assert not (tmp_path / "o").exists()


def test_a_model_file_that_is_neither_mjcf_nor_urdf_is_refused(tmp_path):
    p = tmp_path / "hand.xml"
    p.write_text("<sdf/>")
    with pytest.raises(ValueError, match="root element <sdf>, expected <mujoco> .MJCF. or <robot> .URDF."):
        read_hand_model(str(p))


URDF = """<robot name="two_finger">
  <link name="base"><inertial><mass value="0.5"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="palm"/>
  <joint name="palm_fix" type="fixed"><parent link="base"/><child link="palm"/><origin xyz="0 0 0.02"/></joint>
  <link name="left"><inertial><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="right"><inertial><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_slide" type="prismatic"><parent link="base"/><child link="left"/><origin xyz="0 0.01 0.05"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.05" effort="10" velocity="1"/></joint>
  <joint name="right_slide" type="prismatic"><parent link="base"/><child link="right"/><origin xyz="0 -0.01 0.05"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.05" effort="10" velocity="1"/></joint>
</robot>
"""


def test_a_urdf_hand_gets_a_servo_per_joint_and_retargets_a_pinch(tmp_path, capsys):
    (tmp_path / "two_finger.urdf").write_text(URDF)
    (tmp_path / "two_finger.yaml").write_text(yaml.safe_dump({
        "format_version": 1, "hand": "two_finger", "mode": "pinch", "palm_site": "palm",
        "links": [{"keypoint": 4, "frame": "left", "weight": 1.0, "role": "tip"},
                  {"keypoint": 8, "frame": "right", "weight": 1.0, "role": "tip"}]}))
    robot = RobotHand(read_hand_model(str(tmp_path / "two_finger.urdf")), name="two_finger")
    assert robot.actuator_names == ["left_slide", "right_slide"] and robot.nz == 2
    rc, out, err = _run(capsys, ["synthetic", "--n", "20", "--hand-model", str(tmp_path / "two_finger.urdf"),
                                 "--correspondence", str(tmp_path / "two_finger.yaml"),
                                 "--out", str(tmp_path / "o"), "--no-plots", "--json"])
    assert rc == 0, err
    s = json.loads(out)
    assert s["hand"] == "two_finger" and s["kept"] >= 2
    z = np.load(tmp_path / "o" / "retargeted.npz")
    assert np.all(z["joints"] >= -1e-9) and np.all(z["joints"] <= 0.05 + 1e-9)
