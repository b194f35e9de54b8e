"""The mutation harness (``make mutants``): plausible wrong versions of quadsmc, each of which
the test suite must catch.

Each mutant of ``tools/mutants.toml`` replaces one exact piece of source (``find``, which
must occur exactly once in ``file``) by a wrong version (``replace``) in a copy of the
working tree, and runs the tests named for it (``tests``: pytest node ids or files, as
``.ci/run`` runs them). A mutant is *caught* when those tests fail, *survives* when they
pass; ``equivalent = "reason"`` marks one that cannot change any result (it is applied and
must leave the tests green, so the claim is checked too).

numba compiles from the mutated source: every copy gets its own cache directory
(``XDG_CACHE_HOME``), so no kernel compiled for one mutant is loaded for another. The
unmutated copy runs the union of the tests first: a mutant of a suite that is already red
would prove nothing.

Usage::

    python tools/mutants.py                      # every mutant, 2 at a time
    python tools/mutants.py --only M01,M07 -j 1  # some of them
    python tools/mutants.py --list               # the list, nothing run

Writes ``out/mutants/results.json`` (incrementally: an interrupted run resumes, skipping the
mutants already decided for the same source) and ``docs/mutants.md`` (the last result).
Exit status 0 when every listed mutant is caught (or equivalent and green), 1 otherwise.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
LIST = ROOT / "tools" / "mutants.toml"
OUT = ROOT / "out" / "mutants"
DOC = ROOT / "docs" / "mutants.md"
#: What a copy needs to run the tests.
COPIED = ("src", "tests", "tools", "conftest.py", "pyproject.toml")


def load_mutants(path=LIST) -> list:
    """The mutants of ``path``, each checked: ``id``, ``file``, ``find``, ``replace``,
    ``what``, ``tests`` (and optionally ``equivalent``); ``find`` must occur exactly once."""
    data = tomllib.loads(path.read_text())
    out = []
    for m in data["mutant"]:
        for key in ("id", "file", "find", "replace", "what", "tests"):
            if key not in m:
                raise SystemExit(f"{path}: mutant {m.get('id', '?')} lacks {key!r}")
        text = (ROOT / m["file"]).read_text()
        n = text.count(m["find"])
        if n != 1:
            raise SystemExit(
                f"{path}: mutant {m['id']}: 'find' occurs {n} times in "
                f"{m['file']} (it must occur once)"
            )
        out.append(m)
    ids = [m["id"] for m in out]
    if len(set(ids)) != len(ids):
        raise SystemExit(f"{path}: duplicate mutant ids")
    return out


def _source_key() -> str:
    """A hash of the working tree's sources and tests and of the list (a result is reused
    only for the same code)."""
    h = hashlib.sha256(LIST.read_bytes())
    for base in ("src", "tests"):
        for p in sorted((ROOT / base).rglob("*.py")) + sorted((ROOT / base).rglob("*.toml")):
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _copy(dest: Path) -> None:
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(
                src,
                dest / name,
                ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.egg-info"),
            )
        else:
            shutil.copy2(src, dest / name)


def run_tests(mutant, timeout) -> dict:
    """Apply ``mutant`` (None: none) in a fresh copy, run its tests; the outcome."""
    with tempfile.TemporaryDirectory(prefix="quadsmc-mutant-") as tmp:
        tmp = Path(tmp)
        _copy(tmp)
        tests = mutant["tests"] if mutant else mutant_union()
        if mutant:
            p = tmp / mutant["file"]
            p.write_text(p.read_text().replace(mutant["find"], mutant["replace"], 1))
        env = dict(
            os.environ,
            PYTHONPATH=str(tmp / "src"),
            XDG_CACHE_HOME=str(tmp / "cache"),
            OPENBLAS_NUM_THREADS="1",
            MPLBACKEND="Agg",
            NUMBA_NUM_THREADS="1",
            QUADSMC_TEST_SLOW="1",
        )  # the opt-in tests run too: .ci/run runs them
        env.pop("NUMBA_CACHE_DIR", None)
        cmd = [
            sys.executable,
            "-m",
            "pytest",
            "-x",
            "-q",
            "-p",
            "no:cacheprovider",
            "--no-header",
            "-o",
            "addopts=--doctest-modules",
            *tests,
        ]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout
            )
            code, tail = proc.returncode, (proc.stdout + proc.stderr).strip().splitlines()[-6:]
        except subprocess.TimeoutExpired:
            code, tail = -1, [f"timed out after {timeout} s"]
        return {"returncode": code, "seconds": round(time.perf_counter() - t0, 1), "tail": tail}


def mutant_union() -> list:
    seen = []
    for m in load_mutants():
        for t in m["tests"]:
            if t not in seen:
                seen.append(t)
    return seen


def verdict(mutant, outcome) -> str:
    """``caught``, ``equivalent`` (listed so, and its tests stayed green), or a failure of
    the harness's promise: ``SURVIVED``, ``NO TESTS RAN`` (pytest's exit 5: a mistyped test
    id proves nothing), ``TESTS DID NOT RUN`` (exit 2-4, or a module that could not be
    collected: a file the copy lacks, a usage error: no test failed, so nothing was
    caught; M77 was "caught" so once, its test unable to load tools/golden.py), ``NOT EQUIVALENT``
    (listed as equivalent, yet its tests failed)."""
    code = outcome["returncode"]
    if code == 5:
        return "NO TESTS RAN"
    # a module that could not be collected is named without a test id ("ERROR path - ...")
    uncollected = any(
        line.startswith("ERROR ") and "::" not in line.split(" - ")[0]
        for line in outcome.get("tail", [])
    )
    if code in (2, 3, 4) or (code != 0 and uncollected):
        return "TESTS DID NOT RUN"
    if code == -1:
        return "caught (timeout)"
    failed = code != 0
    if mutant.get("equivalent"):
        return "NOT EQUIVALENT" if failed else "equivalent"
    return "caught" if failed else "SURVIVED"


def _good(v) -> bool:
    return v.startswith("caught") or v == "equivalent"


def _commit() -> str:
    """The checked-out commit (with ``+changes`` when the tree differs from it)."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "src", "tests", "tools"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def write_doc(mutants, results, key) -> None:
    caught = sum(1 for m in mutants if _good(results.get(m["id"], {}).get("verdict", "")))
    lines = [
        "# The mutation harness",
        "",
        "`make mutants` (`tools/mutants.py`) applies each plausible wrong version listed "
        "in `tools/mutants.toml` to a copy of the source and runs the tests named for it, "
        "as CI runs them; every mutant must be caught, or be listed as equivalent with the "
        "reason (and leave those tests green). It is not part of `make test` (each mutant "
        "recompiles the numba kernels: about an hour for the list on 2 cores).",
        "",
        f"Last result: **{caught} of {len(mutants)}** mutants caught or equivalent "
        f"(commit `{_commit()}`, source key `{key}`, "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}).",
        "",
        "| id | area | what is wrong | caught by | result | s |",
        "|---|---|---|---|---|---|",
    ]
    for m in mutants:
        r = results.get(m["id"], {})
        tests = ", ".join(f"`{t.split('::')[-1]}`" for t in m["tests"])
        what = m["what"].replace("|", "\\|")
        eq = f" (equivalent: {m['equivalent']})" if m.get("equivalent") else ""
        lines.append(
            f"| {m['id']} | {m.get('area', '')} | {what}{eq} | {tests} | "
            f"{r.get('verdict', 'not run')} | {r.get('seconds', '')} |"
        )
    DOC.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated mutant ids")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="mutants at a time (default 2)")
    ap.add_argument("--timeout", type=int, default=1800, help="seconds per mutant")
    ap.add_argument("--list", action="store_true", help="print the list and exit")
    ap.add_argument("--fresh", action="store_true", help="ignore earlier results")
    ap.add_argument(
        "--skip-baseline",
        action="store_true",
        help="do not first run the tests unmutated (for a quick check)",
    )
    args = ap.parse_args(argv)
    mutants = load_mutants()
    if args.list:
        for m in mutants:
            print(f"{m['id']}  {m['file']}: {m['what']}")
        return 0
    chosen = mutants
    if args.only:
        ids = set(args.only.split(","))
        chosen = [m for m in mutants if m["id"] in ids]
    OUT.mkdir(parents=True, exist_ok=True)
    store = OUT / "results.json"
    key = _source_key()
    old = json.loads(store.read_text()) if store.exists() and not args.fresh else {}
    results = old.get("results", {}) if old.get("key") == key else {}

    def save():
        tmp = store.with_suffix(".part")
        tmp.write_text(json.dumps({"key": key, "results": results}, indent=2))
        os.replace(tmp, store)

    if "__baseline__" not in results and not args.skip_baseline:
        print("baseline: the unmutated tests ...", flush=True)
        base = run_tests(None, args.timeout)
        if base["returncode"] != 0:
            print("the unmutated tests fail: " + " / ".join(base["tail"]), file=sys.stderr)
            return 1
        results["__baseline__"] = base
        save()
    todo = [m for m in chosen if m["id"] not in results]
    with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(run_tests, m, args.timeout): m for m in todo}
        for fut in cf.as_completed(futures):
            m = futures[fut]
            outcome = fut.result()
            outcome["verdict"] = verdict(m, outcome)
            results[m["id"]] = outcome
            save()
            print(
                f"{m['id']}: {outcome['verdict']} ({outcome['seconds']} s) {m['what']}", flush=True
            )
    write_doc(mutants, results, key)
    bad = [m["id"] for m in chosen if not _good(results[m["id"]]["verdict"])]
    print(
        f"{len(chosen) - len(bad)} of {len(chosen)} caught or equivalent"
        + (f"; survived: {', '.join(bad)}" if bad else "")
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
