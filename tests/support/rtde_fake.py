"""A strict fake of ur_rtde's interfaces, built from the real classes (ur-rtde must be installed).

``unittest.mock.create_autospec`` of ``rtde_control.RTDEControlInterface`` and
``rtde_receive.RTDEReceiveInterface`` refuses a method name the real class does not have. The
classes are pybind11 bindings without inspectable signatures, so each call is also bound
against the overloads their docstrings state (``name(self: T, a: list[float], b: float = 0.25)
-> bool``), with the argument types checked (a bool is no float, a list of lists no pose): a
call no real overload accepts raises TypeError, as the binding would.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any
from unittest import mock

_SIG = re.compile(r"^\d*\.?\s*(\w+)\((.*)\) -> (.+)$")


def _split_params(text: str) -> list[str]:
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[(<":
            depth += 1
        elif ch in "])>":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def overloads(method: Any) -> list[list[tuple[str, str, bool]]]:
    """Each overload of a pybind11 method as [(name, type, has_default)], ``self`` left out."""
    out = []
    for line in (method.__doc__ or "").splitlines():
        m = _SIG.match(line.strip())
        if not m or m.group(2).startswith("*args"):
            continue
        params = []
        for p in _split_params(m.group(2))[1:]:
            name, _, rest = p.partition(":")
            typ, eq, _ = rest.partition("=")
            params.append((name.strip(), typ.strip(), bool(eq)))
        out.append(params)
    return out


def _is(value: Any, typ: str) -> bool:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if typ == "float":
        return number
    if typ == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if typ == "bool":
        return isinstance(value, bool)
    if typ == "str":
        return isinstance(value, str)
    if typ == "list[float]":
        return isinstance(value, list) and all(_is(v, "float") for v in value)
    if typ == "list[list[float]]":
        return isinstance(value, list) and all(_is(v, "list[float]") for v in value)
    return True  # a type this fake does not model


def _accepts(params: list[tuple[str, str, bool]], args: tuple, kwargs: dict) -> bool:
    if len(args) > len(params):
        return False
    names = [p[0] for p in params]
    if any(k not in names[len(args) :] for k in kwargs):
        return False
    for (name, typ, has_default), i in zip(params, range(len(params)), strict=True):
        if i < len(args):
            value = args[i]
        elif name in kwargs:
            value = kwargs[name]
        elif has_default:
            continue
        else:
            return False
        if not _is(value, typ):
            return False
    return True


def strict_fake(cls: type, behaviour: Callable[[str, tuple], Any]) -> Any:
    """An autospec instance of ``cls`` whose every call is checked and answered by ``behaviour``.

    ``behaviour(name, args)`` returns the call's result; calls are recorded on the mock as usual.
    """
    fake = mock.create_autospec(cls, instance=True)
    for name in dir(cls):
        if name.startswith("_"):
            continue
        sigs = overloads(getattr(cls, name))
        if not sigs:
            continue

        def side_effect(*args: Any, _name: str = name, _sigs: list = sigs, **kwargs: Any) -> Any:
            if not any(_accepts(s, args, kwargs) for s in _sigs):
                raise TypeError(f"{cls.__name__}.{_name}{args!r}: no overload of the real method takes these")
            return behaviour(_name, args)

        getattr(fake, name).side_effect = side_effect
    return fake


class FakeRtde:
    """The ur_rtde boundary: autospec instances of the real classes that record their calls.

    A method name the real classes lack, or arguments no overload of the real method takes,
    fails the test (strict_fake above); scripted failures on top.
    """

    def __init__(self, log, protective_after=None, disconnect_after=None, busy_polls=2, on_poll=None):
        self.log = log
        self.polls = 0
        self.protective_after = protective_after
        self.disconnect_after = disconnect_after
        self.busy_polls = busy_polls
        self.on_poll = on_poll
        self.tcp_offset = [0.0] * 6
        self.tcp_pose = [0.0] * 6

    def control(self, host):
        import rtde_control

        self.log.append(("RTDEControlInterface", host))
        return strict_fake(rtde_control.RTDEControlInterface, self._answer)

    def receive(self, host):
        import rtde_receive

        self.log.append(("RTDEReceiveInterface", host))
        return strict_fake(rtde_receive.RTDEReceiveInterface, self._answer)

    def _answer(self, name, args):
        self.log.append((name, *args))
        if name == "isConnected":
            return self.disconnect_after is None or self.polls < self.disconnect_after
        if name == "isProtectiveStopped":
            return self.protective_after is not None and self.polls >= self.protective_after
        if name == "isEmergencyStopped":
            return False
        if name == "getAsyncOperationProgress":
            self.polls += 1
            if self.on_poll:
                self.on_poll(self.polls)
            return 1 if self.polls % (self.busy_polls + 1) else -1
        if name in ("moveJ", "moveL", "setTcp", "freedriveMode", "endFreedriveMode"):
            return True
        if name == "getTCPOffset":
            return list(self.tcp_offset)
        if name == "getActualTCPPose":
            return list(self.tcp_pose)
        if name == "getActualQ":
            return [0.0] * 6
        return None
