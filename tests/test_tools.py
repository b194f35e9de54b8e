"""The project's tools stay in step with the code they act on."""

import collections
from pathlib import Path

from conftest import load_tool as _tool

ROOT = Path(__file__).resolve().parents[1]


def test_every_mutant_applies_once_and_names_tests_that_exist():
    """Each mutant's text occurs exactly once in its file (a reformatted line would make
    the mutant silently vanish) and every test file it names exists."""
    mutants = _tool("mutants")
    listed = mutants.load_mutants()  # raises on a find that is not exactly once
    assert len(listed) >= 25
    for m in listed:
        for t in m["tests"]:
            assert (ROOT / t.split("::")[0]).is_file(), (m["id"], t)


def _bench_script(name):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_profile_lanes_refuses_in_one_line(monkeypatch, capsys):
    """benchmarks/profile_lanes.py: a count below 1, or a missing perf, is one line and
    exit 2, before any work."""
    prof = _bench_script("profile_lanes")
    assert prof.main(["--runs", "0"]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    monkeypatch.setattr(prof.shutil, "which", lambda tool: None if tool == "perf" else tool)
    assert prof.main([]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "perf" in err and "objdump" not in err


def test_profile_lanes_puts_samples_on_their_instructions(capsys):
    """The report's shares come from the samples: vector, scalar, masked, stack operands;
    samples outside the compiled code are counted apart."""
    prof = _bench_script("profile_lanes")
    code = {
        0x10: ("vmulpd", "%ymm1,%ymm2,%ymm3"),
        0x14: ("vmaskmovpd", "%ymm6,%ymm7,0x9800(%r14,%rcx,8)"),
        0x1A: ("vmovsd", "0x20(%rsp),%xmm0"),
        0x20: ("add", "$0x1,%rax"),
    }
    samples = collections.Counter({0x10: 5, 0x14: 2, 0x1A: 2, 0x20: 1, 0x999: 10})
    prof._report(samples, code)
    out = capsys.readouterr().out
    assert "samples: 20, in compiled code 10 (50.0 %)" in out
    assert " 70.0 %  vector (ymm/zmm)" in out
    assert " 20.0 %  scalar floating point (xmm)" in out
    assert " 10.0 %  integer and control" in out
    assert " 20.0 %  masked moves (vmaskmov)" in out
    assert " 20.0 %  operands on the stack" in out
    assert " 50.0 %  vmulpd" in out.split("mnemonics")[1]


def test_a_mutant_whose_tests_cannot_run_is_not_caught():
    """pytest's exit codes: 1 (a test failed) is a catch; 2-4 (collection error,
    interrupted, usage) and 5 (no tests) are not, whatever the mutant; a timeout is."""
    mutants = _tool("mutants")
    m = {"id": "M", "tests": []}
    assert mutants.verdict(m, {"returncode": 1}) == "caught"
    assert mutants.verdict(m, {"returncode": 0}) == "SURVIVED"
    for code in (2, 3, 4):
        assert mutants.verdict(m, {"returncode": code}) == "TESTS DID NOT RUN"
    assert mutants.verdict(m, {"returncode": 5}) == "NO TESTS RAN"
    assert mutants.verdict(m, {"returncode": -1}) == "caught (timeout)"
    # exit 1 with a module that could not be collected: nothing ran (M77's first verdict)
    tail = ["ERROR tests/sim/test_golden.py - FileNotFoundError: [Errno 2] No such", "1 error"]
    assert mutants.verdict(m, {"returncode": 1, "tail": tail}) == "TESTS DID NOT RUN"
    # an error in a test's own set-up is the mutant's doing: caught
    tail = ["ERROR tests/a.py::test_b - ValueError: mutated", "1 error"]
    assert mutants.verdict(m, {"returncode": 1, "tail": tail}) == "caught"
    assert "tools" in mutants.COPIED  # tests that load a tool (test_golden) run in the copy
