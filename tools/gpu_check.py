"""``make gpu-check``: the GPU backend's device code compiled for a Hopper GPU without one.

Compiles `quadsmc.sim.gpu`'s kernel (the scalar kernel's `integrate_one` and everything it
calls, as CUDA device code) to PTX for compute capability 9.0 (the H100 and H200) with
NVIDIA's numba-cuda (``pip install 'quadsmc[gpu]'``, which brings NVVM), then, where the
toolkit's ``ptxas`` is there, assembles it and reports the registers per thread, the
spilled bytes and the stack frame: what bounds the kernel's occupancy, known before any GPU
runs it. Writes ``out/gpu-check/kernel.ptx`` and ``out/gpu-check/gpu-check.json``. No GPU is
used and no speed is claimed: ``make bench-gpu`` measures on one.

numba asks the current device for its compute capability when it compiles a CPU function
(here `integrate_one`) as a device function; with no GPU this tool answers for it (9.0).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "out" / "gpu-check"
CC = (9, 0)


def _ptxas() -> str | None:
    found = shutil.which("ptxas")
    if found:
        return found
    try:
        import nvidia.cuda_nvcc as nvcc  # the toolkit wheel that numba-cuda[cu12] brings
    except ImportError:
        return None
    cand = Path(list(nvcc.__path__)[0]) / "bin" / "ptxas"
    return str(cand) if cand.exists() else None


def main() -> int:
    try:
        from numba import cuda
    except ImportError as e:  # pragma: no cover
        print(f"gpu-check: numba's CUDA target is not importable ({e})")
        return 1
    if getattr(cuda, "implementation", "") != "NVIDIA":
        print(
            "gpu-check: needs NVIDIA's numba-cuda (pip install 'quadsmc[gpu]'); found numba's "
            f"{getattr(cuda, 'implementation', 'unknown')} CUDA target"
        )
        return 1
    import numba.cuda.dispatcher as dispatcher

    class _Hopper:
        compute_capability = CC

    try:
        cuda.get_current_device()
    except Exception:  # no GPU here: answer numba's question for the device we compile for
        dispatcher.get_current_device = lambda: _Hopper()  # type: ignore[attr-defined]

    from quadsmc.sim import gpu

    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ptx, _ = cuda.compile_ptx(gpu.kernel_body(), gpu.kernel_signature(), cc=CC)
    seconds = time.perf_counter() - t0
    (OUT / "kernel.ptx").write_text(ptx)
    report: dict = {
        "compute_capability": ".".join(map(str, CC)),
        "ptx_bytes": len(ptx),
        "compile_seconds": round(seconds, 1),
        "numba": __import__("numba").__version__,
    }
    print(f"gpu-check: PTX for sm_{CC[0]}{CC[1]}: {len(ptx):,} bytes in {seconds:.0f} s")
    ptxas = _ptxas()
    if ptxas is None:
        print("gpu-check: no ptxas here: registers per thread not reported")
    else:
        arch = f"sm_{CC[0]}{CC[1]}"
        proc = subprocess.run(
            [ptxas, "-v", f"-arch={arch}", "-o", os.devnull, str(OUT / "kernel.ptx")],
            capture_output=True,
            text=True,
        )
        text = proc.stdout + proc.stderr
        # the entry function's block: its frame and spills, then its registers
        entry = text[text.find("Compiling entry function") :]
        entry = entry[: entry.find("Compile time")]
        regs = re.search(r"Used (\d+) registers", entry)
        frame = re.search(
            r"(\d+) bytes stack frame, (\d+) bytes spill stores, (\d+) bytes spill loads", entry
        )
        report["ptxas"] = " ".join(entry.split())[:1000]
        if regs:
            report["registers_per_thread"] = int(regs.group(1))
        if frame:
            f, st, ld = map(int, frame.groups())
            report.update(stack_frame_bytes=f, spill_store_bytes=st, spill_load_bytes=ld)
        print(
            f"gpu-check: ptxas {arch}: {report.get('registers_per_thread', '?')} registers per "
            f"thread, stack frame {report.get('stack_frame_bytes', '?')} B, spills "
            f"{report.get('spill_store_bytes', '?')} B stored / "
            f"{report.get('spill_load_bytes', '?')} B loaded"
        )
        if proc.returncode != 0:
            print(text[-2000:])
            return 1
    (OUT / "gpu-check.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"gpu-check: wrote {OUT / 'gpu-check.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
