"""``train-segmenter`` checks its arguments before rendering anything; ``process`` offers the network."""

import pytest

from thermoteach_app.cli import build_parser, main


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--epochs", "0"], "--epochs must be at least 1"), (["--scenes", "0"], "--scenes must be at least 1")],
)
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, extra, message):
    rc = main(["train-segmenter", "--out", str(tmp_path / "m.pt"), *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and message in err and "\n" not in err
    assert not (tmp_path / "m.pt").exists()


def test_existing_output_needs_overwrite(tmp_path, capsys):
    (tmp_path / "m.pt").write_bytes(b"x")
    assert main(["train-segmenter", "--out", str(tmp_path / "m.pt")]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_process_accepts_the_network_segmentation():
    args = build_parser().parse_args(["process", "rec", "--segmentation", "network", "--out", "c.json"])
    assert args.segmentation == "network"
