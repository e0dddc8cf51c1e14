"""numba's disk cache holds: a second process loads every kernel the product uses, compiles none.

Kernels that call other kernels through closure cells were compiled again in every process
(the estimator's point selection: 5.6 s of compile per start); this runs the product's chain
(:func:`thermoteach_app.core.warmup.warm_kernels`) in two fresh processes.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = (
    "import dataclasses, json\n"
    "from thermoteach_app.core.warmup import warm_kernels\n"
    "print('USES=' + json.dumps([dataclasses.asdict(u) for u in warm_kernels()]))\n"
)


def _uses() -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, cwd=ROOT, timeout=280
    )
    assert out.returncode == 0, out.stderr[-2000:]
    line = next(x for x in out.stdout.splitlines() if x.startswith("USES="))
    return json.loads(line[len("USES=") :])


@pytest.mark.slow
def test_a_second_process_loads_every_kernel_from_the_cache():
    _uses()  # compiles what is not cached yet (a fresh checkout), or loads it
    second = _uses()
    used = [u for u in second if u["signatures"]]
    names = {u["name"].rsplit(".", 2)[-2] for u in used}
    # the chain really ran: fusion, the Laplacian and the point selection each compiled something
    assert {"kernels", "_laplacian_kernels", "_select_kernels"} <= names, names
    compiled = [u["name"] for u in used if u["cache_misses"]]
    assert not compiled, f"compiled again in a second process: {compiled}"
    assert all(u["cache_hits"] >= u["signatures"] for u in used)
