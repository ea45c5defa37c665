"""``dextgen-retarget keypoints --sequence``: a motion retargeted in order, smoothly.

The motion is the built-in human hand moving between grasps with a tracker's jitter
(:func:`retargeting.motion.synthetic_motion`); frame by frame its joints jump (the test checks
that they do, so the bound below is not met for free), with ``--sequence`` they do not, and the
fingertips stay close to the targets.
"""

import json

import numpy as np
import pytest

from dextgen.retarget_cli import main
from retargeting.ik import IKOptions
from retargeting.motion import synthetic_motion
from retargeting.pipeline import retarget
from retargeting.preprocess import TargetMaker
from retargeting.hand_files import correspondence
from retargeting.robot_hand import RobotHand
from retargeting.sequence import SequenceOptions, fingertip_rows, joint_jumps, retarget_sequence

LIMIT = 0.3  # rad, the largest frame-to-frame change of any joint allowed with --sequence


@pytest.fixture(scope="module")
def shadow():
    return RobotHand.from_hand("shadow")


@pytest.fixture(scope="module")
def motion():
    return synthetic_motion(100, 4, noise=0.002, seed=0)


def _run(capsys, args):
    rc = main(args)
    out, err = capsys.readouterr()
    return rc, out, err


def test_sequence_bounds_the_jumps_that_frame_by_frame_has(tmp_path, capsys, motion):
    f = tmp_path / "motion.npy"
    np.save(f, motion)
    rc, out, err = _run(capsys, ["keypoints", str(f), "--hand", "shadow", "--out", str(tmp_path / "frames"),
                                 "--no-plots", "--json"])
    assert rc == 0, err
    frames = json.loads(out)
    assert frames["sequence"] is None
    assert frames["jump_rad_max"] > LIMIT  # frame by frame the motion jumps
    rc, out, err = _run(capsys, ["keypoints", str(f), "--hand", "shadow", "--out", str(tmp_path / "seq"),
                                 "--no-plots", "--json", "--sequence"])  # the speed limit by default: 0.25
    assert rc == 0, err
    seq = json.loads(out)
    assert seq["sequence"] == {"warm_start": "previous frame", "smooth": SequenceOptions().smooth,
                               "filter_alpha": 1.0, "max_step_rad": 0.25}
    assert seq["kept"] == frames["kept"] == len(motion)
    assert seq["jump_rad_max"] <= LIMIT and seq["jumps_over_0.3_rad"] == 0
    assert seq["fingertip_mm_median"] <= 1.2 * frames["fingertip_mm_median"]
    # the written joints are the ones measured
    q = np.load(tmp_path / "seq" / "retargeted.npz")["joints"]
    assert np.max(np.abs(np.diff(q, axis=0))) == pytest.approx(seq["jump_rad_max"])


def test_the_penalty_alone_reduces_the_jumps(shadow, motion):
    frames = retarget(motion, "shadow", robot=shadow)
    smooth = retarget_sequence(motion, "shadow", robot=shadow, sequence=SequenceOptions(smooth=5e-4))
    unpenalised = retarget_sequence(motion, "shadow", robot=shadow, sequence=SequenceOptions(smooth=0.0))
    j_frames, j_smooth, j_none = (joint_jumps(r)["jumps_over_0.3_rad"] for r in (frames, smooth, unpenalised))
    assert j_smooth < j_none / 5 and j_smooth < j_frames / 5
    tips = fingertip_rows(correspondence("shadow"))
    assert np.median(smooth.residuals[:, tips]) <= 1.25 * np.median(frames.residuals[:, tips])


def test_the_filter_lags_and_its_residuals_are_the_outputs(shadow):
    """A step in the input: with alpha the first output frame moves by about alpha of the IK's
    step, and the residuals reported are the filtered joints' own."""
    a = synthetic_motion(2, 2, noise=0.0, seed=3, hold=0)
    pts = np.concatenate([np.repeat(a[:1], 3, axis=0), np.repeat(a[1:], 3, axis=0)])
    raw = retarget_sequence(pts, "shadow", robot=shadow, sequence=SequenceOptions(smooth=0.0))
    lp = retarget_sequence(pts, "shadow", robot=shadow, sequence=SequenceOptions(smooth=0.0, filter_alpha=0.5))
    z_raw = np.array([shadow.z_from_q(q) for q in raw.joints])
    z_lp = np.array([shadow.z_from_q(q) for q in lp.joints])
    np.testing.assert_allclose(z_lp[3] - z_lp[2], 0.5 * (z_raw[3] - z_lp[2]), atol=1e-9)
    maker = TargetMaker(shadow, correspondence("shadow"))
    goal = maker.targets(pts[3])
    own = np.linalg.norm(shadow.frame_positions(lp.joints[3], maker.frame_ids) - goal, axis=1)
    np.testing.assert_allclose(lp.residuals[3], own, atol=1e-9)
    assert lp.residuals[3].max() > raw.residuals[3].max()  # (it lags)


def test_the_speed_limit_holds_by_construction(shadow, motion):
    r = retarget_sequence(motion, "shadow", robot=shadow, sequence=SequenceOptions(smooth=0.0, max_step=0.05))
    z = np.array([shadow.z_from_q(q) for q in r.joints])
    assert np.max(np.abs(np.diff(z, axis=0))) <= 0.05 + 1e-9


@pytest.mark.parametrize("args, message", [
    (["--sequence", "--smooth", "-1"], "argument --smooth: expected a finite weight >= 0, got -1"),
    (["--sequence", "--smooth", "nan"], "argument --smooth: expected a finite weight >= 0, got nan"),
    (["--sequence", "--filter-alpha", "0"], "argument --filter-alpha: expected a number in (0, 1]"),
    (["--sequence", "--filter-alpha", "1.5"], "argument --filter-alpha: expected a number in (0, 1]"),
    (["--sequence", "--max-step-rad", "0"], "argument --max-step-rad: expected a finite angle in rad > 0"),
    (["--sequence", "--filter-alpha", "x"], "argument --filter-alpha: expected a number in (0, 1], got 'x'"),
])
def test_bad_weights_are_refused_by_name(tmp_path, capsys, args, message):
    f = tmp_path / "m.npy"
    np.save(f, synthetic_motion(3, 2, seed=0))
    with pytest.raises(SystemExit) as e:
        main(["keypoints", str(f), "--hand", "shadow", "--out", str(tmp_path / "o"), *args])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, message", [
    (["--smooth", "1e-3"], "--smooth is a weight of --sequence"),
    (["--filter-alpha", "0.5"], "--filter-alpha is a weight of --sequence"),
    (["--sequence", "--jobs", "2"], "--sequence solves the frames in order in one process; --jobs 2"),
])
def test_sequence_weights_need_sequence_and_one_process(tmp_path, capsys, args, message):
    f = tmp_path / "m.npy"
    np.save(f, synthetic_motion(3, 2, seed=0))
    rc, _, err = _run(capsys, ["keypoints", str(f), "--hand", "shadow", "--out", str(tmp_path / "o"), *args])
    assert rc == 2 and message in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kw, field", [({"smooth": -1.0}, "smooth"), ({"filter_alpha": 0.0}, "filter_alpha"),
                                       ({"max_step": float("inf")}, "max_step")])
def test_sequence_options_name_the_bad_field(kw, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        SequenceOptions(**kw)
    with pytest.raises(ValueError, match="IKOptions.smooth"):
        IKOptions(smooth=-1.0)
