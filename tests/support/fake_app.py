"""Run ``thermoteach-app`` on the FakeSensor: ``python -m tests.support.fake_app [app options]``.

For tests that need the real event loop of ``main()`` (screenshots): they run it in a child
process, because a test process cannot run a second ``QApplication.exec()`` cleanly.
"""

from __future__ import annotations

import sys

from tests.support.fakes import FakeSensor
from thermoteach_app.ui import app
from thermoteach_app.ui.sources import SourceSpec


def _fake_source(args) -> SourceSpec:
    return SourceSpec(FakeSensor(), "fake source", FakeSensor)


if __name__ == "__main__":
    app.make_default_sensor = _fake_source
    sys.exit(app.main(sys.argv[1:]))
