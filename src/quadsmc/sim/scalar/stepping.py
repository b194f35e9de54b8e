"""The scalar kernel's per-step arithmetic as functions callable from Python, compiled with
the same floating-point freedoms as `quadsmc.sim.scalar.integrate_one` (so a loop written in
Python around `quadsmc.sim.scalar.closed_loop_rhs` reproduces the kernel's states bit for
bit): an RK4 stage's state, the RK4 update, and sampled control's forward-Euler update of
discrete states. `quadsmc.interop.flight_c.fly_in_the_loop` is that loop."""

from __future__ import annotations

from quadsmc.core.jit import jit


@jit
def stage_state(out, y, a, k):
    """out = y + a k (an RK4 stage's state)."""
    for j in range(y.shape[0]):
        out[j] = y[j] + a * k[j]


@jit
def rk4_update(y, dt, k1, k2, k3, k4):
    """y += dt / 6 (k1 + 2 k2 + 2 k3 + k4)."""
    for j in range(y.shape[0]):
        y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@jit
def euler_update(y, start, count, period, dy, dy_start):
    """y[start : start + count] += period dy[dy_start : dy_start + count] (`_sample`'s
    update of the controller's and the position loop's states)."""
    for j in range(count):
        y[start + j] += period * dy[dy_start + j]
