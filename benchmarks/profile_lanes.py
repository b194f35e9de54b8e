"""Where the lane kernel's time goes, instruction by instruction.

``perf record`` samples a batch of the paper scenario (or a baseline's) on one core; the
process writes out its compiled machine code (numba's JIT memory, read from
/proc/self/maps) after the warm-up, and each sample is put on the instruction it hit:

    python benchmarks/profile_lanes.py [--runs 32] [--repeat 3] [--controller NAME]

Prints the kernel's throughput, the share of the samples in compiled code, and there: the
vector instructions (256-bit ymm or 512-bit zmm), scalar floating point (xmm), integer
and control; masked moves (``vmaskmov``: slow on AMD's cores); operands on the stack
(register spills and reloads); the most sampled mnemonics. docs/performance.md quotes it
("No masked stores"). Needs Linux ``perf`` and binutils' ``objdump`` (Debian: linux-perf,
binutils); says so in one line (exit 2) where either is missing. A profile, not a
benchmark: ``make bench`` measures speed.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BENCH_STEP = ["solver.dt=0.001"]  # the step make bench pins (bench_engine.BENCH_STEP)
_INSN = re.compile(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(\S+)\s*(.*)")


def _child(out: Path, runs: int, repeat: int, controller: str | None) -> None:
    """Run the batch: warm up, write the compiled code's mappings to ``out``, time it."""
    import quadsmc
    from quadsmc.sim import engine

    sys.path.insert(0, str(Path(__file__).parent))
    from bench_engine import batch_overrides

    paper = quadsmc.load_scenario("paper", BENCH_STEP + ["solver.kernel=lanes"])
    if controller:
        from quadsmc.studies.comparison import shipped_gains
        from quadsmc.studies.tuning import load_gains

        paper = paper.with_controller(load_gains(shipped_gains(controller)))
    packs = [engine.pack(s) for s in (paper.with_overrides(o) for o in batch_overrides(runs))]
    engine.run_kernel(packs, paper.solver, save_every=paper.solver.n_steps)  # compile or load
    with open("/proc/self/maps") as maps:
        for line in maps:
            f = line.split()
            if "x" in f[1] and len(f) < 6:  # executable, anonymous: numba's JIT memory
                lo, hi = (int(x, 16) for x in f[0].split("-"))
                (out / f"{lo:x}.bin").write_bytes(ctypes.string_at(lo, hi - lo))
    for _ in range(repeat):
        _, _, wall = engine.run_kernel(packs, paper.solver, save_every=paper.solver.n_steps)
        rate = runs * paper.solver.n_steps / wall
        print(f"{runs} runs x {paper.solver.n_steps} steps: {wall:.3f} s, {rate:.3g} steps/s")


def _disassemble(region: Path) -> dict[int, tuple[str, str]]:
    base = int(region.stem, 16)
    text = subprocess.run(
        ["objdump", "-D", "-b", "binary", "-m", "i386:x86-64", f"--adjust-vma={base:#x}",
         str(region)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    code = {}
    for line in text.splitlines():
        m = _INSN.match(line)
        if m:
            code[int(m.group(1), 16)] = (m.group(2), m.group(3))
    return code


def _report(samples: collections.Counter, code: dict[int, tuple[str, str]]) -> None:
    hit = {a: c for a, c in samples.items() if a in code}
    total, n = sum(samples.values()), sum(hit.values())
    print(f"samples: {total}, in compiled code {n} ({100 * n / max(total, 1):.1f} %)")
    if not n:
        return
    kinds: collections.Counter = collections.Counter()
    ops: collections.Counter = collections.Counter()
    masked = stack = 0
    for a, c in hit.items():
        op, args = code[a]
        ops[op] += c
        kinds["vector (ymm/zmm)" if ("ymm" in args or "zmm" in args) else
              "scalar floating point (xmm)" if "xmm" in args else
              "integer and control"] += c  # fmt: skip
        masked += c if op.startswith("vmaskmov") else 0
        stack += c if "(%rsp)" in args else 0
    for k, c in kinds.most_common():
        print(f"  {100 * c / n:5.1f} %  {k}")
    print(f"  {100 * masked / n:5.1f} %  masked moves (vmaskmov)")
    print(f"  {100 * stack / n:5.1f} %  operands on the stack (spills and reloads)")
    print("most sampled mnemonics (share of the compiled code's samples):")
    for op, c in ops.most_common(12):
        print(f"  {100 * c / n:5.1f} %  {op}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=32, help="runs in the batch (default 32)")
    ap.add_argument("--repeat", type=int, default=3, help="timed batches (default 3)")
    ap.add_argument("--controller", default=None, help="a baseline's name (its shipped gains)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.runs < 1 or args.repeat < 1:
        print("profile_lanes: --runs and --repeat take integers >= 1", file=sys.stderr)
        return 2
    if args.child:
        _child(Path(args.child), args.runs, args.repeat, args.controller)
        return 0
    missing = [t for t in ("perf", "objdump") if shutil.which(t) is None]
    if missing:
        print(f"profile_lanes: needs {' and '.join(missing)} (Debian: linux-perf, binutils)",
              file=sys.stderr)  # fmt: skip
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        child = [sys.executable, __file__, "--child", tmp, "--runs", str(args.runs),
                 "--repeat", str(args.repeat)] + (
            ["--controller", args.controller] if args.controller else [])  # fmt: skip
        env = dict(os.environ, NUMBA_NUM_THREADS="1")  # one core: samples of one thread
        rc = subprocess.run(
            ["perf", "record", "-q", "-F", "1999", "-o", str(data), "--", *child], env=env
        ).returncode
        if rc:
            print(f"profile_lanes: perf record ended with {rc}", file=sys.stderr)
            return 2
        ips = subprocess.run(
            ["perf", "script", "-F", "ip", "-i", str(data)],
            capture_output=True, text=True, check=True,
        ).stdout.split()  # fmt: skip
        samples = collections.Counter(int(x, 16) for x in ips)
        code: dict[int, tuple[str, str]] = {}
        for region in Path(tmp).glob("*.bin"):
            code.update(_disassemble(region))
        _report(samples, code)
    return 0


if __name__ == "__main__":
    sys.exit(main())
