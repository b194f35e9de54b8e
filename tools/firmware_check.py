"""``make firmware-check``: the C flight code cross-compiled for a Cortex-M4F (hard float),
with its code size, stack use and worst-case operation count per step.

Needs Debian's ``gcc-arm-none-eabi`` (and ``libnewlib-arm-none-eabi``); without it says so
and exits 1. Writes ``out/firmware/firmware.json`` and prints:

- the object's ``.text``/``.data``/``.bss`` (``arm-none-eabi-size``) and the libm functions
  it calls (their code comes from the firmware's own libm);
- each function's stack frame (``-fstack-usage``), and qsmc_step's worst case (its frame,
  plus the largest libm frame, which newlib does not report: named, not guessed);
- the instructions of ``qsmc_step`` by class from the disassembly, every loop (a backward
  branch; all loops of qsmc_step run over the 4 channels) counted 4 times and both sides of
  every branch counted: an upper bound on the instructions one step executes, and the
  cycles they take at the Cortex-M4 TRM's costs (1 per instruction, 2 per load/store, 3 per
  taken branch, 14 per VDIV/VSQRT) plus ``LIBM_CYCLES`` per libm call - an estimate from
  stated costs, not a measurement on hardware - against the control period at ``CLOCK_HZ``
  (the Crazyflie 2.x's STM32F405 at 168 MHz).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CC = "arm-none-eabi-gcc"
FLAGS = [
    "-std=c99", "-O2", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16",
    "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wdouble-promotion", "-ffp-contract=off",
    "-fno-math-errno", "-fstack-usage",
]  # fmt: skip
CLOCK_HZ = 168e6
#: Assumed cycles of one newlib single-precision powf/sinf/cosf call on a Cortex-M4F (an
#: assumption, stated in the output: measure on the target to replace it).
LIBM_CYCLES = 400


def _is_call(op: str) -> bool:
    """bl/blx (a call), not bls/blt/ble (conditional branches)."""
    return op.split(".")[0] in ("bl", "blx")


def main() -> int:
    sys.path.insert(0, str(ROOT / "src"))
    if shutil.which(CC) is None:
        print(f"firmware-check: {CC} not found (Debian: apt install gcc-arm-none-eabi "
              "libnewlib-arm-none-eabi)")  # fmt: skip
        return 1
    import quadsmc
    from quadsmc.interop.flight_c import c_sources, gains_header

    scenario = quadsmc.load_scenario("paper-realistic")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, text in c_sources().items():
            (tmp / name).write_text(text)
        (tmp / "quadsmc_gains.h").write_text(gains_header(scenario))
        obj = tmp / "quadsmc_asotbsmc.o"
        subprocess.run([CC, *FLAGS, "-c", str(tmp / "quadsmc_asotbsmc.c"), "-o", str(obj)],
                       check=True, cwd=tmp)  # fmt: skip
        size = subprocess.run(["arm-none-eabi-size", str(obj)], capture_output=True,
                              text=True, check=True).stdout.split("\n")[1].split()  # fmt: skip
        su = {}
        for line in (tmp / "quadsmc_asotbsmc.su").read_text().splitlines():
            where, nbytes, kind = line.split("\t")
            su[where.rsplit(":", 1)[-1]] = (int(nbytes), kind)
        dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(obj)], capture_output=True,
                             text=True, check=True).stdout  # fmt: skip
    body = dis.split("<qsmc_step>:")[1].split("\n\n")[0]
    ins = []
    for line in body.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{4}\s?)+\s+(\S+)\s*(.*)", line)
        if m:
            ins.append((int(m.group(1), 16), m.group(2), m.group(3)))
    weight = [1] * len(ins)
    for addr, op, args in ins:
        target = re.match(r"([0-9a-f]+)\s+<", args)
        if op.startswith("b") and not _is_call(op) and target:
            to = int(target.group(1), 16)
            if to < addr:  # a loop over the channels: its body runs 4 times
                for j, (a2, _, _) in enumerate(ins):
                    if to <= a2 <= addr:
                        weight[j] = 4
    calls: dict[str, int] = {}
    cycles = 0
    counts = {"fpu": 0, "div_sqrt": 0, "load_store": 0, "branch": 0, "other": 0}
    for (_, op, args), w in zip(ins, weight):
        if _is_call(op):
            fn = re.search(r"<([a-z_]+)>", args)
            name = fn.group(1) if fn else "?"
            calls[name] = calls.get(name, 0) + w
            cycles += w * (3 + LIBM_CYCLES)
        elif op.startswith(("vdiv", "vsqrt")):
            counts["div_sqrt"] += w
            cycles += 14 * w
        elif op.startswith("v"):
            counts["fpu"] += w
            cycles += (
                2 if op.startswith(("vldr", "vstr", "vldm", "vstm", "vpush", "vpop")) else 1
            ) * w
        elif op.startswith(("ldr", "str", "ldm", "stm", "push", "pop")):
            counts["load_store"] += w
            cycles += 2 * w
        elif op.startswith("b") or op.startswith("it"):
            counts["branch"] += w
            cycles += 3 * w
        else:
            counts["other"] += w
            cycles += w
    period = 1.0 / float(scenario.control.rate)
    step_s = cycles / CLOCK_HZ
    report = {
        "target": "Cortex-M4F, " + " ".join(FLAGS[1:6]),
        "text_bytes": int(size[0]),
        "data_bytes": int(size[1]),
        "bss_bytes": int(size[2]),
        "stack_bytes": {k: v[0] for k, v in su.items()},
        "qsmc_step_instructions_static": len(ins),
        "qsmc_step_instructions_worst_case": sum(weight),
        "instructions_by_class_worst_case": counts,
        "libm_calls_worst_case": calls,
        "assumed_libm_cycles_per_call": LIBM_CYCLES,
        "estimated_worst_case_cycles": cycles,
        "clock_hz": CLOCK_HZ,
        "estimated_worst_case_step_us": 1e6 * step_s,
        "control_period_us": 1e6 * period,
        "fraction_of_period": step_s / period,
        "note": "cycle figures are estimated from stated per-instruction costs and an "
        "assumed libm cost, not measured on hardware",
    }
    out = ROOT / "out" / "firmware"
    out.mkdir(parents=True, exist_ok=True)
    (out / "firmware.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"target: {report['target']}")
    print(f"code: .text {size[0]} B, .data {size[1]} B, .bss {size[2]} B (libm calls: "
          f"{', '.join(sorted(calls))})")  # fmt: skip
    for fn, (nbytes, kind) in su.items():
        print(f"stack: {fn} {nbytes} B ({kind})")
    print(f"qsmc_step: {len(ins)} instructions, at most {sum(weight)} executed per step "
          f"(loops x4, both branches): {counts}; libm calls {calls}")  # fmt: skip
    print(f"estimated worst case: {cycles} cycles = {1e6 * step_s:.1f} us at "
          f"{CLOCK_HZ / 1e6:g} MHz, {100 * step_s / period:.2f} % of the {1e6 * period:g} us "
          f"period (estimate: {LIBM_CYCLES} cycles assumed per libm call; "
          "not measured)")  # fmt: skip
    print(f"wrote {out / 'firmware.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
