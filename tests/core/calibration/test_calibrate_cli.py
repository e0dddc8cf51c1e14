import numpy as np
import pytest

from thermoteach_app.cli import main
from thermoteach_app.core.calibration.calibration_file import load_rig, read_calibration
from thermoteach_app.core.calibration.simulate import write_simulated_session
from thermoteach_app.core.frames import Rig


@pytest.fixture(scope="module")
def small_session_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("session")
    return write_simulated_session(out, n_views=8, seed=4, rgb_scale=0.4, depth_scale=0.4)


def test_rig_and_robot_commands(small_session_dir, tmp_path, capsys):
    import json

    truth = Rig.from_dict(json.loads((small_session_dir / "truth.json").read_text())["rig"])
    assert main(["calibrate", "rig", str(small_session_dir), "--out", str(tmp_path / "rig.yaml")]) == 0
    out = capsys.readouterr().out
    assert "thermal: RMS" in out and "robot (touch_points)" in out
    rig = load_rig(tmp_path / "rig.yaml")
    assert abs(rig.thermal_camera.fx / truth.thermal_camera.fx - 1) < 0.01
    assert np.linalg.norm(rig.T_base_sensor.translation - truth.T_base_sensor.translation) < 1e-3
    pairs = small_session_dir / "touch_pairs.csv"
    assert main(["calibrate", "robot", "--pairs", str(pairs), "--out", str(tmp_path / "robot.yaml")]) == 0
    t = read_calibration(tmp_path / "robot.yaml").transforms["T_base_sensor"]
    np.testing.assert_allclose(
        t.matrix, rig.T_base_sensor.matrix, atol=1e-6
    )  # same pairs (CSV: 0.1 um steps)


def test_stereo_command_gives_the_baseline(tmp_path, small_rig, board, few_views, capsys):
    import cv2

    for k, v in enumerate(few_views * 2):  # the same 4 poses twice: intrinsics need >= 4 views
        cv2.imwrite(str(tmp_path / f"rgb_{k}.png"), v.rgb[..., ::-1])
        np.save(tmp_path / f"th_{k}.npy", v.thermal_c)
    args = [
        "calibrate",
        "stereo",
        "--images-a",
        str(tmp_path / "rgb_*.png"),
        "--images-b",
        str(tmp_path / "th_*.npy"),
    ]
    args += [
        "--modality-b",
        "thermal",
        "--board",
        "9x6",
        "--square",
        "0.02",
        "--out",
        str(tmp_path / "st.yaml"),
    ]
    assert main(args) == 0
    assert "baseline" in capsys.readouterr().out
    t = read_calibration(tmp_path / "st.yaml").transforms["T_a_b"]
    true_baseline = np.linalg.norm((small_rig.T_rgb_sensor @ small_rig.T_sensor_thermal).translation)
    assert abs(np.linalg.norm(t.translation) / true_baseline - 1) < 0.05


def test_intrinsics_command_on_real_photographs(tmp_path, capsys, webcam):
    args = [
        "calibrate",
        "intrinsics",
        "--images",
        str(webcam / "left*.jpg"),
        "--board",
        "7x7",
        "--square",
        "0.025",
    ]
    assert main(args + ["--out", str(tmp_path / "cam.yaml")]) == 0
    out = capsys.readouterr().out
    assert "RMS" in out and "left01.jpg" in out
    cam = read_calibration(tmp_path / "cam.yaml").cameras["rgb"]
    assert cam.width == 640 and cam.height == 480


def test_user_errors_are_one_line(tmp_path, capsys):
    assert (
        main(
            [
                "calibrate",
                "intrinsics",
                "--images",
                str(tmp_path / "*.png"),
                "--board",
                "9x6",
                "--square",
                "0.02",
                "--out",
                str(tmp_path / "x.yaml"),
            ]
        )
        == 2
    )
    assert "no files match" in capsys.readouterr().err
    bad = tmp_path / "pairs.csv"
    bad.write_text("x,y,z\n1,2,3\n")
    assert main(["calibrate", "robot", "--pairs", str(bad), "--out", str(tmp_path / "r.yaml")]) == 2
    assert "header must be" in capsys.readouterr().err
    assert main(["calibrate", "rig", str(tmp_path), "--out", str(tmp_path / "r.yaml")]) == 2
    assert "session.json" in capsys.readouterr().err


def test_intrinsics_skips_non_images_and_reports_the_whole_image_error(tmp_path, capsys, webcam):
    """issue 11: a README among the photographs is skipped with a warning; no next-view hint at the end."""
    import shutil

    for f in sorted(webcam.glob("left*.jpg"))[:8]:
        shutil.copy(f, tmp_path / f.name)
    (tmp_path / "README.md").write_text("not an image")
    args = ["calibrate", "intrinsics", "--images", str(tmp_path / "*"), "--board", "7x7", "--square", "0.025"]
    assert main([*args, "--out", str(tmp_path / "cam.yaml")]) == 0
    cap = capsys.readouterr()
    assert "README.md: not an image file, skipped" in cap.err
    assert "model error over the whole image" in cap.out and "next view" not in cap.out
    # a board size that matches no view stops after the first five images, naming the option
    bad = ["calibrate", "intrinsics", "--images", str(tmp_path / "*"), "--board", "9x6", "--square", "0.025"]
    assert main([*bad, "--out", str(tmp_path / "bad.yaml")]) == 2
    err = capsys.readouterr().err
    assert "--board 9x6" in err and "first 5 images" in err and not (tmp_path / "bad.yaml").exists()


def test_zero_usable_views_lists_the_reason_per_view(tmp_path, capsys):
    import cv2

    for k in range(3):
        cv2.imwrite(str(tmp_path / f"blank_{k}.png"), np.full((120, 160), 128, np.uint8))
    args = [
        "calibrate",
        "intrinsics",
        "--images",
        str(tmp_path / "*.png"),
        "--board",
        "9x6",
        "--square",
        "0.02",
    ]
    assert main([*args, "--out", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert "0 usable views of 3" in err
    assert all(f"blank_{k}.png: board not found" in err for k in range(3))


def test_robot_refuses_a_bad_registration_and_names_the_worst_pairs(tmp_path, capsys):
    rng = np.random.default_rng(1)
    rows = ["base_x,base_y,base_z,sensor_x,sensor_y,sensor_z"]
    rows += [",".join(f"{x:.4f}" for x in rng.uniform(-1, 1, 6)) for _ in range(8)]
    (tmp_path / "pairs.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "robot.yaml"
    args = ["calibrate", "robot", "--pairs", str(tmp_path / "pairs.csv"), "--out", str(out)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "above --max-residual 2 mm" in err and "worst: pair" in err and "nothing written" in err
    assert not out.exists()
    assert main([*args, "--max-residual", "5000"]) == 0 and out.exists()
    out.unlink()
    assert main([*args, "--force"]) == 0 and out.exists()
    assert "writing anyway" in capsys.readouterr().err


def test_handeye_command_writes_the_same_yaml(tmp_path, capsys):
    import json

    from thermoteach_app.core.calibration.simulate import write_simulated_hand_eye

    session = write_simulated_hand_eye(tmp_path / "he", n_views=6, seed=3, scale=0.4)
    assert main(["calibrate", "handeye", str(session), "--out", str(tmp_path / "he.yaml")]) == 0
    assert "hand-eye" in capsys.readouterr().out
    truth = Rig.from_dict(json.loads((session / "truth.json").read_text())["rig"])
    t = read_calibration(tmp_path / "he.yaml").transforms["T_base_sensor"]
    assert np.linalg.norm(t.translation - truth.T_base_sensor.translation) < 0.5e-3


def test_rig_resolution_scale_writes_intrinsics_for_the_other_size(small_session_dir, tmp_path, capsys):
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    args = ["calibrate", "rig", str(small_session_dir), "--resolution-scale", "2.5"]
    assert main([*args, "--out", str(tmp_path / "rig.yaml")]) == 0
    assert "intrinsics scaled from 512x410 to 1280x1025" in capsys.readouterr().out
    rig = load_rig(tmp_path / "rig.yaml")
    full = default_rig()
    assert abs(rig.rgb_camera.fx / full.rgb_camera.fx - 1) < 0.01
    assert (rig.thermal_camera.width, rig.thermal_camera.height) == (320, 256)
