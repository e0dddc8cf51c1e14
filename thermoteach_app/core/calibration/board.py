"""The copper-plastic chessboard: geometry and materials.

Board frame
-----------
Origin at the first inner corner (the corner OpenCV reports first, after
:func:`thermoteach_app.core.calibration.detect.canonical_order`), x along a row of inner
corners (``cols`` of them), y down the columns (``rows``), z into the board (away from a camera
that sees its front), metres. Square ``(i, j)`` (column ``i`` in ``0..cols``, row ``j`` in
``0..rows``) covers ``x in [(i - 1) s, i s]``, ``y in [(j - 1) s, j s]`` with ``s`` the square
size. A plastic frame of width ``border_m`` surrounds the squares (it is the quiet zone the
detectors need and is lit and heated like the plastic squares).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.errors import ThermoTeachError


class BoardError(ThermoTeachError):
    """A board description that cannot be used (bad size, square size, parity)."""


@dataclass(frozen=True)
class ChessboardModel:
    """A chessboard of copper and plastic squares.

    Attributes
    ----------
    cols, rows:
        Inner corners per row and per column. Default 9 x 6 (10 x 7 squares): ``cols + rows``
        is odd, so the board looks different after a half turn and its corner order can be
        fixed from the square colours (needed to pair views between cameras).
    square_m:
        Edge of a square in metres. Default 20 mm: 15 thermal pixels at 1 m with the FLIR A35
        (1.3 mm/px), and the whole board (0.24 m wide) still fits the thermal image at 0.65 m.
    copper_parity:
        Square ``(i, j)`` is copper when ``(i + j) % 2 == copper_parity``. Default 0: the corner
        squares are copper, like the black corners of a printed board.
    border_m:
        Width of the plastic frame around the squares. Default 20 mm (one square): a quiet zone
        of one square is what findChessboardCornersSB asks for.
    """

    cols: int = 9
    rows: int = 6
    square_m: float = 0.020
    copper_parity: int = 0
    border_m: float = 0.020

    def __post_init__(self) -> None:
        if self.cols < 2 or self.rows < 2:
            raise BoardError(f"board must have at least 2 x 2 inner corners, got {self.cols}x{self.rows}")
        if not (np.isfinite(self.square_m) and self.square_m > 0):
            raise BoardError(f"board square size must be a positive length in metres, got {self.square_m}")
        if self.copper_parity not in (0, 1):
            raise BoardError(f"board copper_parity must be 0 or 1, got {self.copper_parity}")
        if not (np.isfinite(self.border_m) and self.border_m >= 0):
            raise BoardError(f"board border must be >= 0 m, got {self.border_m}")

    @property
    def pattern_size(self) -> tuple[int, int]:
        """(cols, rows): OpenCV's ``patternSize``."""
        return (self.cols, self.rows)

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    @property
    def orientation_unique(self) -> bool:
        """True when a half turn changes the board's look (``cols + rows`` odd, ``cols != rows``)."""
        return (self.cols + self.rows) % 2 == 1

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """Outer edge of the frame in board coordinates: (x_min, x_max, y_min, y_max), metres."""
        s, b = self.square_m, self.border_m
        return (-s - b, self.cols * s + b, -s - b, self.rows * s + b)

    @property
    def center_m(self) -> NDArray[np.float64]:
        """(3,) centre of the inner-corner grid in the board frame, metres."""
        return np.array([(self.cols - 1) * self.square_m / 2, (self.rows - 1) * self.square_m / 2, 0.0])

    def object_points(self) -> NDArray[np.float64]:
        """(cols * rows, 3) inner corners in the board frame (m), row-major like OpenCV's output."""
        j, i = np.mgrid[0 : self.rows, 0 : self.cols]
        pts = np.stack([i.ravel() * self.square_m, j.ravel() * self.square_m, np.zeros(i.size)], axis=1)
        return pts.astype(np.float64)

    def outline_m(self) -> NDArray[np.float64]:
        """(4, 3) outer corners of the frame in the board frame (m)."""
        x0, x1, y0, y1 = self.extent_m
        return np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])

    def material(self, x_m: NDArray[np.float64], y_m: NDArray[np.float64]) -> NDArray[np.int8]:
        """Material at board coordinates (any equal shapes, m): 0 off the board, 1 plastic, 2 copper."""
        s = self.square_m
        x0, x1, y0, y1 = self.extent_m
        on_board = (x_m >= x0) & (x_m < x1) & (y_m >= y0) & (y_m < y1)
        i = np.floor(x_m / s).astype(np.int64) + 1
        j = np.floor(y_m / s).astype(np.int64) + 1
        in_squares = (i >= 0) & (i <= self.cols) & (j >= 0) & (j <= self.rows)
        copper = in_squares & ((i + j) % 2 == self.copper_parity)
        out = np.where(on_board, np.int8(1), np.int8(0)).astype(np.int8)
        out[copper & on_board] = 2
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "cols": self.cols,
            "rows": self.rows,
            "square_m": self.square_m,
            "copper_parity": self.copper_parity,
            "border_m": self.border_m,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ChessboardModel:
        try:
            return cls(
                cols=int(d["cols"]),
                rows=int(d["rows"]),
                square_m=float(d["square_m"]),
                copper_parity=int(d.get("copper_parity", 0)),
                border_m=float(d.get("border_m", 0.0)),
            )
        except KeyError as exc:
            raise BoardError(f"board description lacks the field {exc.args[0]!r}") from exc


def parse_board_size(text: str) -> tuple[int, int]:
    """Parse ``"COLSxROWS"`` (inner corners), e.g. ``"9x6"`` -> ``(9, 6)``.

    >>> parse_board_size("7x7")
    (7, 7)
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", text)
    if not m:
        raise BoardError(f"board size {text!r} is not COLSxROWS inner corners, e.g. 9x6")
    cols, rows = int(m.group(1)), int(m.group(2))
    if cols < 2 or rows < 2:
        raise BoardError(f"board size {text!r}: need at least 2 x 2 inner corners")
    return cols, rows
