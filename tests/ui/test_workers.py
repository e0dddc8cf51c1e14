"""Worker threads given up on stop stay alive until they finish (Qt aborts on a running QThread destroyed)."""

import gc
import threading

from thermoteach_app.ui.workers import _RETIRED, LiveEstimateWorker, wait_retired_threads


class _SlowLive:
    """A live estimate whose frame takes until ``release`` is set (a loaded machine)."""

    def __init__(self) -> None:
        self.wakeup = threading.Event()
        self.wakeup.set()
        self.release = threading.Event()
        self.started = threading.Event()
        self.published = []

    def process_pending(self):
        self.wakeup.clear()
        self.started.set()
        self.release.wait(10.0)
        return "snapshot"

    def publish(self, snapshot) -> None:
        self.published.append(snapshot)


def test_a_live_estimate_slower_than_the_stop_timeout_is_kept_until_it_ends(qtbot):
    live = _SlowLive()
    worker = LiveEstimateWorker(live)
    worker.start()
    assert live.started.wait(5.0)
    assert worker.stop(timeout_s=0.05) is False  # still estimating its frame
    thread = _RETIRED[-1]
    assert thread.isRunning() and not worker.is_running
    del worker
    gc.collect()  # without the retired list the QThread would be destroyed here, running: abort
    assert thread.isRunning()
    assert wait_retired_threads(timeout_s=0.05) is False
    live.release.set()
    assert wait_retired_threads() is True
    assert thread not in _RETIRED
    qtbot.wait(50)  # the snapshot of a stopped worker is never published
    assert live.published == []
