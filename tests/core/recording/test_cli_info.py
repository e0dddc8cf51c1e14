import json
import subprocess
import sys
from pathlib import Path

import pytest
from recording_synth import DT_S, N_FRAMES

from thermoteach_app.cli import main


def _flip_a_bit(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


def test_info_text(rec_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(rec_path)]) == 0
    out = capsys.readouterr().out
    assert f"Recording {rec_path}" in out
    assert f"frames        {N_FRAMES}\n" in out
    assert f"duration      {(N_FRAMES - 1) * DT_S:.3f} s" in out
    assert "frame rate    30.000 Hz (nominal 30 Hz)" in out
    assert "status        closed cleanly" in out
    assert "depth       128 x 102  16-bit grey PNG, m = count * 0.0001, 0 = no value" in out
    assert "thermal     320 x 256  16-bit grey PNG, degC = count * 0.01 - 273.15, 0 = no value" in out
    assert "rgb         128 x 102  8-bit RGB PNG" in out
    assert "kind=fake" in out
    assert (
        f"ground truth  yes: per-frame truth for {N_FRAMES} of {N_FRAMES} frames; stroke polyline of 57 points"
        in out
    )


def test_info_json_and_recovered_status(rec_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    meta = rec_path / "metadata.json"
    d = json.loads(meta.read_text())
    d.update(closed=False, frame_count=None)
    meta.write_text(json.dumps(d))
    assert main(["info", "--json", str(rec_path)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["frames"] == N_FRAMES and s["status"] == "recovered"
    assert s["duration_s"] == pytest.approx((N_FRAMES - 1) * DT_S)
    assert s["frame_rate_hz"] == pytest.approx(30.0)
    assert s["streams"]["depth"]["scale"] == 1e-4
    assert s["cameras"]["thermal"]["width"] == 320
    assert s["ground_truth"] == {"present": True, "frames_with_truth": N_FRAMES, "stroke_points": 57}
    assert main(["info", str(rec_path)]) == 0
    assert "status        not closed: recovered" in capsys.readouterr().out


def test_info_bad_recording(rec_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (rec_path / "rgb/000002.png").unlink()
    assert main(["info", str(rec_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"thermoteach info: error: {rec_path / 'rgb/000002.png'}: file of frame 2 is missing\n"


def test_info_verify_finds_a_corrupt_frame(rec_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _flip_a_bit(rec_path / "thermal/000004.png")
    assert main(["info", str(rec_path)]) == 0  # sizes are right: only decoding finds it
    capsys.readouterr()
    assert main(["info", "--verify", str(rec_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "thermal/000004.png: checksum mismatch" in err[0]


def test_info_subprocess(rec_path: Path, tmp_path: Path) -> None:
    ok = subprocess.run(
        [sys.executable, "-m", "thermoteach_app.cli", "info", str(rec_path)], capture_output=True, text=True
    )
    assert ok.returncode == 0 and f"frames        {N_FRAMES}" in ok.stdout and ok.stderr == ""
    bad = subprocess.run(
        [sys.executable, "-m", "thermoteach_app.cli", "info", str(tmp_path / "missing")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == f"thermoteach info: error: {tmp_path / 'missing'}: recording folder is missing\n"
