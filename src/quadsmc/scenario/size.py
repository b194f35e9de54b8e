"""Whether the run a scenario asks for fits: its steps and its saved samples against the
memory available now (`_check_size`, part of the one validation)."""

from __future__ import annotations

import os

from quadsmc.core.schema import ConfigError

#: Floats kept per saved sample, an upper bound over every option: the closed-loop state,
#: the interval means and the signals a `quadsmc.Result` derives (the controller's
#: diagnostics, references, disturbances, views, rotors).
FLOATS_PER_SAMPLE = 512
#: Steps one run may take (the kernels count steps in 64-bit integers; a run this long
#: would take days).
MAX_STEPS = 2**40


def available_memory() -> int:
    """Bytes of memory available now (Linux's MemAvailable; else the physical memory)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**63


def _check_size(solver) -> None:
    """The run the solver settings ask for fits: at least ``save_every`` steps, no more
    than `MAX_STEPS`, and its saved samples in the memory available now (estimated at
    `FLOATS_PER_SAMPLE` floats each); the message names the fields that set it."""
    span = f"solver.t_start = {solver.t_start:g} s to solver.t_final = {solver.t_final:g} s"
    steps = (solver.t_final - solver.t_start) / solver.dt  # a float: it may overflow
    if not steps <= MAX_STEPS:
        raise ConfigError(
            f"solver.dt = {solver.dt:g} s gives {steps:.3g} RK4 steps from {span}: at most "
            f"{MAX_STEPS:.3g} are allowed (a larger dt or a shorter run)"
        )
    n = solver.n_steps
    if n < solver.save_every:
        raise ConfigError(
            f"solver.dt = {solver.dt:g} s gives {n} RK4 step(s) from {span}, fewer than "
            f"solver.save_every = {solver.save_every}: a smaller dt or save_every is needed"
        )
    need = (n // solver.save_every + 1) * FLOATS_PER_SAMPLE * 8
    have = available_memory()
    if need > have:
        raise ConfigError(
            f"solver.dt = {solver.dt:g} s and solver.save_every = {solver.save_every} over "
            f"{span} save {n // solver.save_every + 1:.3g} samples, about "
            f"{need / 2**30:.3g} GiB; {have / 2**30:.3g} GiB are available: a larger "
            "save_every or dt, or a shorter run, is needed"
        )
