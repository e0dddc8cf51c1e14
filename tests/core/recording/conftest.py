from pathlib import Path

import pytest
from recording_synth import N_FRAMES, FakeSensor

from thermoteach_app.core.recording import record


@pytest.fixture
def rec_path(tmp_path: Path) -> Path:
    """A cleanly closed recording of N_FRAMES synthetic frames with ground truth."""
    return record(FakeSensor(N_FRAMES), tmp_path / "rec")
