"""``process`` reads no truth with classical segmentation, refuses an empty recording, and
``evaluate`` checks that the contact path belongs to the ``--truth`` recording."""

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from thermoteach_app.cli import main
from thermoteach_app.core.contact_path import load_contact_path
from thermoteach_app.core.recording import Recording, RecordingWriter
from thermoteach_app.core.sensors.simulated.rig import default_rig


@pytest.fixture(scope="module")
def rec(tmp_path_factory) -> Path:
    """A short simulated stroke at the app's half resolution (with per-frame truth labels).

    (At quarter resolution the classical segmentation leaves too few fingertip points for the
    capsule fit in most frames: 2 contact points, too few for evaluate's step figures.)
    """
    out = tmp_path_factory.mktemp("sim") / "line"
    argv = [
        "simulate",
        "--length",
        "0.05",
        "--speed",
        "0.05",
        "--seconds",
        "1.6",
        "--resolution-scale",
        "0.5",
    ]
    assert main([*argv, "--seed", "7", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def classical_path(rec, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paths") / "classical.json"
    assert main(["process", str(rec), "--quiet", "--out", str(out)]) == 0
    return out


def _one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    prefix = f"thermoteach {command}: error: "
    assert err[0].startswith(prefix), err[0]
    return err[0][len(prefix) :]


def test_classical_segmentation_reads_no_truth(rec, classical_path, tmp_path, capsys):
    """Without its label images the recording gives exactly the same contact path."""
    labels = sorted((rec / "labels").glob("*.png"))
    assert len(labels) == len(Recording.open(rec)) > 0
    bare = tmp_path / "bare"
    shutil.copytree(rec, bare)
    shutil.rmtree(bare / "labels")
    out = tmp_path / "bare.json"
    assert main(["process", str(bare), "--quiet", "--out", str(out)]) == 0
    got, want = load_contact_path(out), load_contact_path(classical_path)
    assert len(want) > 0
    np.testing.assert_array_equal(got.positions_sensor_m, want.positions_sensor_m)
    np.testing.assert_array_equal(got.frame_indices, want.frame_indices)
    assert got.gaps == want.gaps
    # the truth segmentation does need them: one line naming the first missing file
    assert main(["process", str(bare), "--segmentation", "truth", "--out", str(tmp_path / "t.json")]) == 2
    assert _one_error_line(capsys, "process") == f"{bare / 'labels/000000.png'}: file of frame 0 is missing"


def test_an_unreadable_label_image_does_not_stop_classical_processing(rec, classical_path, tmp_path, capsys):
    """A 16-bit label PNG (a wrong truth file) matters only to the truth segmentation."""
    bad = tmp_path / "bad"
    shutil.copytree(rec, bad)
    label = bad / "labels" / "000003.png"
    png16 = cv2.imencode(".png", np.zeros(cv2.imread(str(label), cv2.IMREAD_UNCHANGED).shape, np.uint16))[1]
    label.write_bytes(png16.tobytes())
    out = tmp_path / "bad.json"
    assert main(["process", str(bad), "--quiet", "--out", str(out)]) == 0
    np.testing.assert_array_equal(
        load_contact_path(out).positions_sensor_m, load_contact_path(classical_path).positions_sensor_m
    )
    assert main(["process", str(bad), "--segmentation", "truth", "--out", str(tmp_path / "t.json")]) == 2
    assert str(label) in _one_error_line(capsys, "process")


def test_an_empty_recording_is_an_error(tmp_path, capsys):
    empty = tmp_path / "empty"
    RecordingWriter(empty, default_rig(depth_scale=0.1, rgb_scale=0.1), {"kind": "none"}).close()
    assert len(Recording.open(empty)) == 0
    out = tmp_path / "p.json"
    assert main(["process", str(empty), "--out", str(out)]) == 2
    assert _one_error_line(capsys, "process") == f"{empty}: the recording has no frames"
    assert not out.exists()


def test_the_path_records_where_it_came_from(rec, classical_path):
    doc = json.loads(classical_path.read_text())
    assert doc["recording"] == str(rec.resolve())
    assert doc["recording_id"] == Recording.open(rec).identity()
    assert doc["recording_id"].startswith("sha256:") and len(doc["recording_id"]) == 7 + 64


def test_evaluate_of_its_own_recording(rec, classical_path, tmp_path, capsys):
    assert main(["evaluate", str(classical_path), "--truth", str(rec), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_points"] == len(load_contact_path(classical_path))
    # a copy of the recording elsewhere is the same recording (same identity)
    moved = tmp_path / "moved"
    shutil.copytree(rec, moved)
    assert main(["evaluate", str(classical_path), "--truth", str(moved), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {**d, "truth": str(moved)}


def test_evaluate_against_another_recording_is_refused(rec, classical_path, tmp_path, capsys):
    other = tmp_path / "other"
    shutil.copytree(rec, other)
    meta = json.loads((other / "metadata.json").read_text())
    meta["created_utc"] = "2000-01-01T00:00:00.000000Z"  # another take: same folder layout, other identity
    (other / "metadata.json").write_text(json.dumps(meta, indent=2))
    assert main(["evaluate", str(classical_path), "--truth", str(other)]) == 2
    message = _one_error_line(capsys, "evaluate")
    assert message.startswith(
        f"{classical_path}: the contact path was made from another recording ({rec.resolve()})"
    )
    assert message.endswith(f"than --truth {other} (their recording_id differs)")
    # without an identity (an older file), the recording folder is compared
    doc = json.loads(classical_path.read_text())
    del doc["recording_id"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    assert main(["evaluate", str(old), "--truth", str(other)]) == 2
    assert _one_error_line(capsys, "evaluate") == (
        f"{old}: the contact path was made from {rec.resolve()}, not from --truth {other}"
    )
    assert main(["evaluate", str(old), "--truth", str(rec), "--json"]) == 0
    # with neither, nothing can be checked: said so, and evaluated
    doc["recording"] = None
    old.write_text(json.dumps(doc))
    assert main(["evaluate", str(old), "--truth", str(other), "--json"]) == 0
    assert "names no recording" in capsys.readouterr().err


def test_a_recording_without_any_touch_exits_1_with_its_reason(tmp_path, capsys):
    """A finger that only hovers: process writes the empty path, says why in one line, exits 1."""
    rec = tmp_path / "hover"
    # the recording ends during the approach, the fingertip still 20 mm above (hover 0.5 s, approach 0.6 s)
    argv = ["simulate", "--seconds", "0.8", "--resolution-scale", "0.25", "--seed", "3", "--out", str(rec)]
    assert main(argv) == 0
    capsys.readouterr()
    out = tmp_path / "p.json"
    assert main(["process", str(rec), "--quiet", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    # the fingertip is 20 mm or more above the plate: no fingertip is fitted that far from it
    assert err[0].startswith(f"thermoteach process: {rec}: no fingertip could be fitted near the object")
    assert "0 with a fingertip" in err[0]
    assert "with a hand" in err[0] and "0 with a touch" in err[0]
    assert len(load_contact_path(out)) == 0


def test_process_names_the_points_the_planner_will_leave_out(rec, tmp_path, capsys, monkeypatch):
    """A contact point that jumps 5 cm off the stroke between two frames: process says which frame."""
    import dataclasses

    from thermoteach_app.core.estimator import source

    real = source.estimate_contact_path

    def with_a_jump(*args, **kwargs):
        path = real(*args, **kwargs)
        pos = path.positions_sensor_m.copy()
        pos[len(pos) // 2] += [0.05, 0.0, 0.0]
        return dataclasses.replace(path, positions_sensor_m=pos)

    monkeypatch.setattr(source, "estimate_contact_path", with_a_jump)
    out = tmp_path / "jump.json"
    assert main(["process", str(rec), "--out", str(out)]) == 0
    path = load_contact_path(out)
    frame = int(path.frame_indices[len(path) // 2])
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("note: 1 outlier(s) removed (1 jump)")
    assert lines[-1].split(" at frames ")[1].split(" when planning")[0] == str(frame)
    # every point stays in the file, the jumped one included
    assert lines[-2].startswith(f"{len(path)} contact points")
    assert path.positions_sensor_m[len(path) // 2][0] - path.positions_sensor_m[len(path) // 2 - 1][0] > 0.04
