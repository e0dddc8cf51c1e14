"""Shared fixtures of the segmentation tests."""

import pytest


@pytest.fixture
def one_torch_thread():
    """torch on one thread for the test (the network tests' timing-free determinism), restored after."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
