"""The core must import and work where Qt cannot be imported at all (a headless server)."""

import subprocess
import sys
from pathlib import Path

import thermoteach_app

PACKAGE = Path(thermoteach_app.__file__).parent

SCRIPT = r"""
import importlib, pkgutil, sys
class BlockQt:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {'PySide6', 'PyQt5', 'PyQt6', 'pyvistaqt', 'qtpy', 'shiboken6'}:
            raise ImportError('Qt is blocked in this test: ' + name)
        return None
sys.meta_path.insert(0, BlockQt())
import thermoteach_app.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, 'thermoteach_app.core.')]
for name in names:
    importlib.import_module(name)
import thermoteach_app.cli
print(len(names))
"""


def test_every_core_module_imports_without_qt():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 5


def test_no_core_source_mentions_qt_imports():
    offenders = []
    for f in (PACKAGE / "core").rglob("*.py"):
        for line in f.read_text().splitlines():
            s = line.strip()
            if s.startswith(("import ", "from ")) and any(
                q in s for q in ("PySide6", "pyvistaqt", "PyQt", "qtpy")
            ):
                offenders.append(f"{f}: {s}")
    assert not offenders
