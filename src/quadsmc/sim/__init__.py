"""Simulation: the entry point (`quadsmc.sim.engine`), the integrators behind it (the scalar
kernel `quadsmc.sim.scalar`, the lane kernel `quadsmc.sim.lanes`, SciPy's solvers) and the
result they make (`quadsmc.sim.result`)."""
