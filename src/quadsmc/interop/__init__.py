"""Other tools: python-control systems (`quadsmc.interop.python_control`, whose names
``quadsmc.interop.X`` also reach) and RotorPy (`quadsmc.interop.rotorpy_adapter`,
`quadsmc.interop.rotorpy_frames`)."""

from quadsmc.core._lazy import forwarding

__getattr__ = forwarding(__name__, "quadsmc.interop.python_control")
