"""What every field of a scenario file may hold: one `Spec` per field, table by table.

`quadsmc.scenario.validation` checks a configuration against these; a new field of a
section is one more entry here (docs/architecture.md). Units and meanings are those of the
dataclass each table fills (`SolverSettings`, `PlantParams`, `ReferenceTerm`, ...).
"""

from __future__ import annotations

import math

from quadsmc.core.schema import Spec
from quadsmc.inputs.disturbances import DIST_CHANNELS, DisturbanceTerm
from quadsmc.inputs.references import REF_CHANNELS, ReferenceTerm
from quadsmc.vehicle.actuators import ALLOCATIONS
from quadsmc.vehicle.assembly import MODELS
from quadsmc.vehicle.paper_model import STATE_NAMES
from quadsmc.vehicle.params import PLANT_PRESETS, PLANT_RANGES, PRINTED_MODEL_FORMS

#: How `quadsmc.sim.result.Result.save` may store signals (time is always float64).
SAVED_PRECISIONS = ("float64", "float32")

#: The [report] fields with a plain spec (the others are checked in `validation._report`).
REPORT_SPECS = {
    # the comparison runs of `quadsmc run` (acceleration sources, realistic counterpart)
    "variant_precision": Spec("str", choices=SAVED_PRECISIONS),
    # and which of their signals they keep: those the report reads, or every one
    "variant_signals": Spec("str", choices=("compared", "all")),
}

SOLVER_SPECS = {
    "method": Spec("str", choices=("rk4", "RK45", "DOP853", "LSODA")),
    "dt": Spec("float", low=0.0, low_open=True),
    "t_start": Spec("float"),
    "t_final": Spec("float"),
    "save_every": Spec("int", low=1),
    "sign_evaluation": Spec("str", choices=("per_stage", "held")),
    "rtol": Spec("float", low=0.0, low_open=True),
    "atol": Spec("float", low=0.0, low_open=True),
    "max_step": Spec("float", low=0.0),
    "kernel": Spec("str", choices=("auto", "scalar", "lanes", "gpu")),
    "divergence_limit": Spec("float", low=0.0, low_open=True),
    "attitude_limit": Spec("float", low=0.0, high=math.pi / 2, low_open=True),
}

PLANT_SPECS = (
    {"preset": Spec("str", choices=tuple(PLANT_PRESETS))}
    | {
        k: Spec("float", low=lo, high=None if math.isinf(hi) else hi, low_open=not inc)
        for k, (lo, hi, inc) in PLANT_RANGES.items()
    }
    | {"as_printed": Spec("strs", choices=("eq18_gyro_signs",))}
)
#: The design model's fields: the plant's, and every printed form of the model (eq. 20's
#: gains are a belief only).
MODEL_SPECS = PLANT_SPECS | {"as_printed": Spec("strs", choices=tuple(PRINTED_MODEL_FORMS))}
INITIAL_SPECS = {k: Spec("float") for k in STATE_NAMES}

_REF_SPECS = {
    "channel": Spec("str", choices=REF_CHANNELS),
    "kind": Spec("str", choices=tuple(ReferenceTerm.KINDS)),
    "amplitude": Spec("float"),
    "t_start": Spec("float", infinite=True),
    "t_end": Spec("float", infinite=True),
    "angular_frequency": Spec("float", low=0.0),
    "phase": Spec("float"),
    "duration": Spec("float", low=0.0),
    "waypoints": Spec("floats"),
    "times": Spec("floats"),
}
#: Fields of a waypoint kind; every other field of [[reference]] belongs to the other kinds.
_WAYPOINT_FIELDS = ("channel", "kind", "waypoints", "times")
_DIST_SPECS = {
    "channel": Spec("str", choices=DIST_CHANNELS),
    "kind": Spec("str", choices=tuple(DisturbanceTerm.KINDS)),
    "amplitude": Spec("float"),
    "t_start": Spec("float", infinite=True),
    "t_end": Spec("float", infinite=True),
    "angular_frequency": Spec("float"),
    "phase": Spec("float"),
    "period": Spec("float", low=0.0, low_open=True),
    "width": Spec("float", low=0.0),
}
_TOP = (
    "name",
    "description",
    "seed",
    "plant",
    "model",
    "dynamics",
    "actuators",
    "sensors",
    "control",
    "wind",
    "position",
    "controller",
    "initial",
    "reference",
    "disturbance",
    "solver",
    "report",
)

POSITION_SPECS = {
    "enabled": Spec("bool"),
    "proportional": Spec("vec2", low=0.0, low_open=True),
    "derivative": Spec("vec2", low=0.0, low_open=True),
    "filter_bandwidth": Spec("float", low=0.0, low_open=True),
    "max_tilt": Spec("float", low=0.0, high=math.pi / 2, low_open=True, high_open=True),
}

WIND_SPECS = {
    "mean": Spec("vec3"),
    "gust_amplitude": Spec("vec3"),
    "gust_start": Spec("float", low=0.0),
    "gust_length": Spec("float", low=0.0, low_open=True),
    "turbulence_intensity": Spec("vec3", low=0.0),
    "turbulence_scale": Spec("vec3", low=0.0, low_open=True),
    "turbulence_airspeed": Spec("float", low=0.0, low_open=True),
    "pressure_height": Spec("float"),
}

CONTROL_SPECS = {"rate": Spec("float", low=0.0), "delay": Spec("float", low=0.0)}

SENSOR_SPECS = {
    "position_noise": Spec("vec4", low=0.0),
    "position_bias": Spec("vec4"),
    "rate_noise": Spec("vec4", low=0.0),
    "rate_bias": Spec("vec4"),
    "acceleration_noise": Spec("vec4", low=0.0),
    "acceleration_bias": Spec("vec4"),
    "horizontal_noise": Spec("float", low=0.0),
    "accelerometer": Spec("bool"),
    "accelerometer_noise": Spec("vec3", low=0.0),
    "accelerometer_bias": Spec("vec3"),
    "rate": Spec("float", low=0.0),
}

DYNAMICS_SPECS = {
    "model": Spec("str", choices=tuple(MODELS)),
    "linear_drag": Spec("vec3", low=0.0),
    "ground_effect": Spec("bool"),
    "rotor_radius": Spec("float", low=0.0, low_open=True),
    "rotor_height": Spec("float", low=0.0, low_open=True),
    "rotor_drag": Spec("vec2", low=0.0),
    "blade_flapping": Spec("float", low=0.0),
    "hub_height": Spec("float", low=0.0),
}
ACTUATOR_SPECS = {
    "max_rotor_speed": Spec("float", low=0.0, low_open=True, infinite=True),
    "min_rotor_speed": Spec("float", low=0.0),
    "motor_time_constant": Spec("float", low=0.0),
    "speed_quantum": Spec("float", low=0.0),
    "allocation": Spec("str", choices=tuple(ALLOCATIONS)),
}
