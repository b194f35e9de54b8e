"""The compile notice (`quadsmc.core.jit.COMPILE_NOTICE`): one line on stderr, once per
process, for a compile of quadsmc's own kernels, and only when asked for (a terminal, or
``QUADSMC_COMPILE_NOTICE=1``)."""

from __future__ import annotations

from types import SimpleNamespace

from quadsmc.core import jit


def _event(module):
    fn = SimpleNamespace(__module__=module)
    return SimpleNamespace(data={"dispatcher": SimpleNamespace(py_func=fn)})


def test_a_quadsmc_compile_is_announced_once(monkeypatch, capsys):
    monkeypatch.setenv(jit.COMPILE_NOTICE_ENV, "1")
    notice = jit._CompileNotice()
    notice.on_start(_event("numpy_user_code"))  # another package's numba function
    assert capsys.readouterr().err == ""
    notice.on_start(_event("quadsmc.sim.scalar.integrate"))
    notice.on_start(_event("quadsmc.sim.lanes.kernel"))
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("quadsmc: compiling the simulation kernels")


def test_the_notice_is_off_when_not_asked_for(monkeypatch, capsys):
    monkeypatch.setenv(jit.COMPILE_NOTICE_ENV, "0")
    notice = jit._CompileNotice()
    notice.on_start(_event("quadsmc.sim.scalar.integrate"))
    monkeypatch.delenv(jit.COMPILE_NOTICE_ENV)  # unset: only on a terminal (captured here)
    notice.on_start(_event("quadsmc.sim.scalar.integrate"))
    assert capsys.readouterr().err == ""
