"""Named robot presets: :func:`pioneer_like` (the default) and :func:`small_lab_robot`.

Sources of the values: :mod:`annav_gym.params` (module docstring) for the Pioneer
3-DX-class robot; the small robot is TurtleBot/e-puck-scale, as its docstring says.
"""

from __future__ import annotations

from annav_gym.params import ChassisParams, MotorParams, RobotParams, WheelParams


def pioneer_like() -> RobotParams:
    """Pioneer 3-DX-class robot (9 kg, 195 mm wheels, 12 V); see the module docstring."""
    return RobotParams()


def small_lab_robot() -> RobotParams:
    """A lighter 2.5 kg lab robot with 6 V motors (TurtleBot/e-puck-scale chassis, faster)."""
    return RobotParams(
        chassis=ChassisParams(
            mass_kg=2.5,
            yaw_inertia_kgm2=0.02,
            length_m=0.22,
            width_m=0.2,
            com_offset_m=-0.02,
            caster_offset_m=-0.08,
            footprint_offset_m=-0.03,
        ),
        wheel=WheelParams(radius_m=0.035, track_m=0.16, inertia_kgm2=3e-5),
        motor=MotorParams(
            resistance_ohm=2.5,
            inductance_h=1.0e-3,
            torque_constant_nm_per_a=0.0072,
            back_emf_v_s_per_rad=0.0072,
            gear_ratio=30.0,
            gear_efficiency=0.75,
            rotor_inertia_kgm2=1.0e-6,
            viscous_friction_nms=2e-4,
            coulomb_friction_nm=2e-3,
            voltage_max_v=6.0,
            current_limit_a=0.6,  # 25 % of the 2.4 A stall current, as the default
        ),
        name="small_lab_robot",
    )


PRESETS = {"pioneer_like": pioneer_like, "small_lab_robot": small_lab_robot}
"""Named robot presets (name -> factory)."""


def make_robot(name: str | RobotParams) -> RobotParams:
    """Return the preset called ``name`` (a ``RobotParams`` passes through).

    ``ValueError`` lists the valid names.
    """
    if isinstance(name, RobotParams):
        return name
    if not isinstance(name, str):
        raise ValueError(f"robot must be a preset name or RobotParams, got {name!r}")
    try:
        return PRESETS[name]()
    except KeyError:
        raise ValueError(
            f"unknown robot preset {name!r}; valid presets: {sorted(PRESETS)}"
        ) from None
