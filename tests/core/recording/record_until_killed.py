"""Child process of the kill test: records synthetic frames into argv[1] until it is killed."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recording_synth import FakeSensor  # noqa: E402

from thermoteach_app.core.recording import record  # noqa: E402

if __name__ == "__main__":
    record(FakeSensor(None), sys.argv[1])
