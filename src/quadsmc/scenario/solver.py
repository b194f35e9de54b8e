"""The ``[solver]`` table: how a scenario is integrated (`SolverSettings`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SolverSettings"]


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate.

    Attributes
    ----------
    method : str
        ``rk4`` (fixed-step classical Runge-Kutta, compiled; the default because the control
        derivative contains sgn()), or scipy's ``RK45``, ``DOP853``, ``LSODA`` (reference
        path for cross-checks; LSODA stalls on the discontinuous right-hand side).
    dt : float
        RK4 step, s. Range (0, inf).
    t_start, t_final : float
        Simulated interval, s; t_final > t_start.
    save_every : int
        Keep every k-th RK4 step, steps (scipy: output spacing dt * save_every). Range
        [1, inf).
    sign_evaluation : str
        ``per_stage``: sgn(sigma) evaluated at each RK4 stage; ``held``: evaluated at the
        step's start and held over its four stages (what a sampled implementation does).
    rtol, atol : float
        scipy tolerances: rtol dimensionless, atol in the unit of each state (rad, m,
        rad/s, m/s, ...). Range (0, inf).
    max_step : float
        scipy's largest step, s; 0 means ``dt``. Range [0, inf).
    kernel : str
        Which compiled RK4 kernel integrates a batch (``method = "rk4"``): ``scalar`` (one run
        at a time, every option decided at run time), ``lanes`` (`quadsmc.sim.lanes`: several
        runs per instruction, specialised per controller option set; for the ideal paper
        plant under ``asotbsmc`` with the second layer, Omega' neglected and the
        ``measured``, ``nominal`` or ``estimated`` acceleration; anything else falls back to
        ``scalar``) or ``auto`` (``lanes`` for an eligible batch of at least
        `quadsmc.sim.engine.AUTO_LANES_MIN_RUNS` runs, else ``scalar``). The two kernels agree
        to rounding (about 1e-10 relative over the paper's 40 s, tests/sim/test_lanes.py).
        ``gpu`` (`quadsmc.sim.gpu`): the scalar kernel's source compiled for a CUDA GPU, one
        thread per run, every option; never chosen by ``auto``, and refused before any
        work where neither a GPU nor numba's CUDA simulator is there.
    divergence_limit : float
        A run stops with status ``diverged`` when any state's magnitude exceeds this, in
        the unit of that state (rad, m, rad/s, m/s, or the controller state's own).
        Range (0, inf).
    attitude_limit : float
        ... or when |roll| or |pitch| exceeds this, rad (the thrust gain cos(theta)cos(phi)
        of eq. (20) vanishes at pi/2). On the rigid body, which has no such singularity,
        its Euler view is checked at the saved samples (the controllers' design model
        still has it: the vehicle has tumbled). Range (0, pi/2].

    Examples
    --------
    >>> from quadsmc import SolverSettings
    >>> sv = SolverSettings(dt=2e-3, t_final=1.0)
    >>> sv.n_steps, sv.method
    (500, 'rk4')

    A scenario's ``[solver]`` table fills these fields:

    >>> import quadsmc
    >>> quadsmc.load_scenario("paper", ["solver.dt=5e-4"]).solver.n_steps
    80000
    """

    method: str = "rk4"
    dt: float = 1e-3
    t_start: float = 0.0
    t_final: float = 40.0
    save_every: int = 2
    sign_evaluation: str = "per_stage"
    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float = 0.0
    kernel: str = "auto"
    divergence_limit: float = 1e6
    attitude_limit: float = 1.5

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps from ``t_start`` to ``t_final``, steps."""
        return int(round((self.t_final - self.t_start) / self.dt))
