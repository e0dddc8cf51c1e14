"""Send URScript programs to a UR controller's secondary interface (TCP port 30002).

A program sent there replaces whatever runs on the controller and starts at once. The sender
only transmits: it does not know when the program ends, so a program split into parts
(:func:`~thermoteach_app.core.robot.urscript.urscript_programs`) is sent part by part with a
``wait`` callback between parts (for example polling RTDE's runtime state). Only paths that
passed their checks can be turned into programs, so nothing unchecked is ever sent.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Sequence

from thermoteach_app.core.robot.errors import RobotConnectionError

SECONDARY_PORT = 30002


class URScriptSender:
    """Sends URScript text over TCP.

    Parameters
    ----------
    host:
        Controller address.
    port:
        30002 (secondary interface; 30001 primary and 30003 real-time also accept scripts).
    timeout_s:
        Connect and send timeout: 5 s, well above a LAN round trip; a controller that does not
        answer in that time is not there.
    """

    def __init__(self, host: str, port: int = SECONDARY_PORT, timeout_s: float = 5.0) -> None:
        self.host, self.port, self.timeout_s = host, int(port), float(timeout_s)

    def send(self, program: str) -> None:
        """Send one program (must start with ``def`` and end with its call)."""
        if not program.lstrip().startswith("def "):
            raise ValueError("a URScript program must start with 'def NAME():'")
        data = program.encode("ascii")
        if not data.endswith(b"\n"):
            data += b"\n"
        try:
            with socket.create_connection((self.host, self.port), timeout=self.timeout_s) as sock:
                sock.sendall(data)
                sock.shutdown(socket.SHUT_WR)
        except OSError as exc:
            raise RobotConnectionError(
                f"cannot send the URScript program to {self.host}:{self.port}: {exc}"
            ) from None

    def send_all(self, programs: Sequence[str], wait: Callable[[int], None] | None = None) -> None:
        """Send parts in order, calling ``wait(i)`` after part ``i`` (except the last)."""
        if len(programs) > 1 and wait is None:
            raise ValueError("several program parts need a wait callback that blocks until a part ends")
        for i, program in enumerate(programs):
            self.send(program)
            if wait is not None and i < len(programs) - 1:
                wait(i)
