import numpy as np
import pytest

from thermoteach_app.core.calibration.board import BoardError, ChessboardModel, parse_board_size


def test_object_points_row_major_like_opencv():
    b = ChessboardModel(cols=4, rows=3, square_m=0.01)
    p = b.object_points()
    assert p.shape == (12, 3)
    np.testing.assert_allclose(p[1], [0.01, 0.0, 0.0])
    np.testing.assert_allclose(p[4], [0.0, 0.01, 0.0])
    np.testing.assert_allclose(p[-1], [0.03, 0.02, 0.0])


def test_material_parity_and_frame():
    b = ChessboardModel(cols=9, rows=6, square_m=0.02, copper_parity=0, border_m=0.02)
    s = 0.02
    # square (0, 0) (corner square, top left) is copper; its neighbour (1, 0) plastic
    assert b.material(np.array([-0.5 * s]), np.array([-0.5 * s]))[0] == 2
    assert b.material(np.array([0.5 * s]), np.array([-0.5 * s]))[0] == 1
    # the opposite corner square (9, 6): 9 + 6 odd -> plastic (the board is not half-turn symmetric)
    assert b.material(np.array([8.5 * s]), np.array([5.5 * s]))[0] == 1
    # frame is plastic, beyond it nothing
    assert b.material(np.array([-1.5 * s]), np.array([0.0]))[0] == 1
    assert b.material(np.array([-2.5 * s]), np.array([0.0]))[0] == 0
    assert b.orientation_unique
    assert not ChessboardModel(cols=7, rows=7).orientation_unique


def test_round_trip_and_errors():
    b = ChessboardModel(cols=5, rows=4, square_m=0.03, copper_parity=1, border_m=0.01)
    assert ChessboardModel.from_dict(b.to_dict()) == b
    with pytest.raises(BoardError, match="square size"):
        ChessboardModel(square_m=-1.0)
    with pytest.raises(BoardError, match="square_m"):
        ChessboardModel.from_dict({"cols": 3, "rows": 3})
    assert parse_board_size("9x6") == (9, 6)
    with pytest.raises(BoardError, match="COLSxROWS"):
        parse_board_size("nine by six")
