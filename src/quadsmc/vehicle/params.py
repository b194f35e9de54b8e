"""Physical parameters of the quadrotor, with units, and named presets.

The controller gains live with their controller (``quadsmc.controllers``); this module holds
only what describes the vehicle. Every field is in SI units.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

__all__ = ["CRAZYFLIE_2", "HUMMINGBIRD", "PlantParams", "PAPER_2015", "PLANT_PRESETS"]


@dataclass(frozen=True)
class PlantParams:
    """Rigid-body and rotor parameters of the paper's quadrotor model (eqs. 10, 16-20).

    Attributes
    ----------
    mass : float
        Vehicle mass m, kg. Allowed range (0, inf).
    arm_length : float
        Distance l from the centre of mass to each rotor axis, m (eq. 10). Range (0, inf).
    gravity : float
        Gravitational acceleration g, m/s^2. Range [0, inf).
    inertia_x, inertia_y, inertia_z : float
        Body moments of inertia I_x, I_y, I_z, kg m^2 (eq. 18, printed there as l_x, l_y,
        l_z; erratum E3). Range (0, inf).
    rotor_inertia : float
        Propeller/rotor inertia J_p about its spin axis, kg m^2 (eq. 18's l_p). Range [0, inf).
    thrust_factor : float
        Rotor thrust factor k in f_i = k w_i^2, N s^2 (eq. 3). Not given by the paper: the
        OS4 value b = 3.13e-5 of Bouabdallah et al. (erratum E2). Range (0, inf).
    drag_factor : float
        Rotor drag (reaction-moment) factor d in tau_i = d w_i^2, N m s^2. Not given by the
        paper: the OS4 value 7.5e-7 (erratum E2). Range (0, inf).
    as_printed : tuple of str
        Equations of the model taken as the paper prints them rather than as corrected
        (docs/errata.md), no unit: ``eq18_gyro_signs`` (erratum E3: the gyroscopic terms
        of roll and pitch with the same sign, -J_p/I_y phi' Omega in pitch; such a model
        does work on the body, so it is not energy-consistent; the paper's model of
        eqs. 16-20 only, not the rigid body), ``eq20_input_gains`` (erratum E4: input gains
        l/I_x, l/I_y, l/I_z of eq. 20 for torque inputs; a belief of a design model only,
        ``[model]``, never the simulated vehicle). Default (): the corrected model.

    Examples
    --------
    >>> from quadsmc import PAPER_2015
    >>> round(PAPER_2015.moment_factor, 4)
    0.024
    """

    mass: float = 0.65
    arm_length: float = 0.23
    gravity: float = 9.81
    inertia_x: float = 7.5e-3
    inertia_y: float = 7.5e-3
    inertia_z: float = 1.3e-2
    rotor_inertia: float = 6.5e-5
    thrust_factor: float = 3.13e-5
    drag_factor: float = 7.5e-7
    as_printed: tuple = ()

    @property
    def moment_factor(self) -> float:
        """Force-to-moment factor c = d / k of the mixer (eq. 10), m."""
        return self.drag_factor / self.thrust_factor

    @property
    def hover_thrust(self) -> float:
        """Total thrust m g that holds the vehicle level, N."""
        return self.mass * self.gravity

    def to_dict(self) -> dict:
        d = asdict(self)
        d["as_printed"] = list(self.as_printed)
        return d

    def pack(self) -> np.ndarray:
        """Flat float array in the layout of `PLANT_LAYOUT` for the compiled kernel.

        The last entries are derived once here (reciprocals and inertia ratios of eq. 18)
        so the hot loop multiplies instead of dividing.
        """
        ix, iy, iz, jp = self.inertia_x, self.inertia_y, self.inertia_z, self.rotor_inertia
        # erratum E3: the printed eq. (18) gives pitch's gyroscopic term roll's sign
        gyro_y = -jp / iy if "eq18_gyro_signs" in self.as_printed else jp / iy
        # erratum E4: the printed eq. (20) divides the torques by I / l, not I
        gain = self.arm_length if "eq20_input_gains" in self.as_printed else 1.0
        return np.array(
            [
                self.mass,
                self.arm_length,
                self.gravity,
                ix,
                iy,
                iz,
                jp,
                self.thrust_factor,
                self.moment_factor,
                gain / ix,
                gain / iy,
                gain / iz,
                1.0 / self.mass,
                (iy - iz) / ix,
                (iz - ix) / iy,
                (ix - iy) / iz,
                jp / ix,
                gyro_y,
                1.0 / self.arm_length,
                1.0 / self.moment_factor,
                1.0 / self.thrust_factor,
            ],
            dtype=np.float64,
        )


#: Names of the entries of `PlantParams.pack`, in order.
PLANT_LAYOUT = (
    "mass",
    "arm_length",
    "gravity",
    "inertia_x",
    "inertia_y",
    "inertia_z",
    "rotor_inertia",
    "thrust_factor",
    "moment_factor",
    "inv_inertia_x",
    "inv_inertia_y",
    "inv_inertia_z",
    "inv_mass",
    "roll_inertia_ratio",
    "pitch_inertia_ratio",
    "yaw_inertia_ratio",
    "roll_gyro_ratio",
    "pitch_gyro_ratio",
    "inv_arm_length",
    "inv_moment_factor",
    "inv_thrust_factor",
)

#: Allowed ranges (low, high, low_inclusive) used by scenario validation.
PLANT_RANGES = {
    "mass": (0.0, np.inf, False),
    "arm_length": (0.0, np.inf, False),
    "gravity": (0.0, np.inf, True),
    "inertia_x": (0.0, np.inf, False),
    "inertia_y": (0.0, np.inf, False),
    "inertia_z": (0.0, np.inf, False),
    "rotor_inertia": (0.0, np.inf, True),
    "thrust_factor": (0.0, np.inf, False),
    "drag_factor": (0.0, np.inf, False),
}

#: Table 1 of the paper, completed with the OS4 thrust and drag factors (erratum E2).
PAPER_2015 = PlantParams()

#: A Crazyflie 2.x (about 30 g): RotorPy's ``crazyflie_params`` (mass, inertia, arm, k_eta,
#: k_m after Forster 2015, "System identification of the Crazyflie 2.0 nano quadrocopter",
#: ETH Zurich), flown as the + vehicle of eq. (10) with the arm to each rotor. ASSUMPTION:
#: rotor inertia 3.5e-8 kg m^2 (a 0.2 g, 23 mm blade pair; RotorPy has no gyroscopic term).
CRAZYFLIE_2 = PlantParams(
    mass=0.03,
    arm_length=0.043,
    inertia_x=1.43e-5,
    inertia_y=1.43e-5,
    inertia_z=2.89e-5,
    rotor_inertia=3.5e-8,
    thrust_factor=2.3e-8,
    drag_factor=7.8e-10,
)

#: An AscTec Hummingbird (0.5 kg): RotorPy's ``hummingbird_params`` (mass, inertia, arm,
#: k_eta, k_m), flown as the + vehicle of eq. (10). ASSUMPTION: rotor inertia 3e-5 kg m^2
#: (8-inch propellers; half the paper's vehicle's).
HUMMINGBIRD = PlantParams(
    mass=0.5,
    arm_length=0.17,
    inertia_x=3.65e-3,
    inertia_y=3.68e-3,
    inertia_z=7.03e-3,
    rotor_inertia=3e-5,
    thrust_factor=5.57e-6,
    drag_factor=1.36e-7,
)

#: Named vehicles for ``[plant] preset`` (and ``[model] preset``).
PLANT_PRESETS = {"PAPER_2015": PAPER_2015, "CRAZYFLIE_2": CRAZYFLIE_2, "HUMMINGBIRD": HUMMINGBIRD}

#: Printed forms of the model (`PlantParams.as_printed`): name -> erratum (docs/errata.md).
PRINTED_MODEL_FORMS = {"eq18_gyro_signs": "E3", "eq20_input_gains": "E4"}

PLANT_FIELDS = tuple(f.name for f in fields(PlantParams))
