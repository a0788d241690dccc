"""Closed-form and semi-analytic reference solutions (numpy/scipy) for checking the simulator.

Package conventions used by every function here: SI units; the cylinder (radius R, E* = E/(1−ν²)) is still and
the rigid flat slides at ``v``, so the mean entrainment speed of the lubrication literature is u_m = v/2 and the
literature's reduced modulus is E′ = 2E*. Modules:

* :mod:`.hertz` — dry Hertz line contact (a, p_H, p(x), gap and log-kernel displacement).
* :mod:`.rigid` — rigid cylinder, isoviscous, fully flooded (Martin problem): load, film, pressure, friction,
  Reynolds (Swift–Stieber) and half-Sommerfeld conditions; constants C_R = 4.894968, C_HS = 4.
* :mod:`.soft_ehl` — smooth isoviscous-elastic (soft-EHL) film thickness: the tabulated results of the numerical
  reference solver for all speeds, the IE asymptote, and literature formulas with their verification status;
  :mod:`.soft_ehl_solver` — that independent numerical solver; :mod:`._ehl_groups` — the dimensionless groups
  both use.
* :mod:`.squeeze` — squeeze films: rigid cylinder and parallel strip, constant-load closed forms.
"""

from .hertz import (
    hertz_displacement_rel,
    hertz_gap,
    hertz_half_width,
    hertz_mean_pressure,
    hertz_peak_pressure,
    hertz_pressure,
    log_kernel_integral,
)
from .rigid import (
    C_HALF_SOMMERFELD,
    C_REYNOLDS,
    K_REYNOLDS,
    RATIO_REYNOLDS_HALF_SOMMERFELD,
    TAN_THETA_C,
    THETA_C,
    martin_constants,
    martin_constants_quadrature,
    mean_speed,
    rigid_flux,
    rigid_friction,
    rigid_load,
    rigid_max_pressure,
    rigid_min_film,
    rigid_outlet,
    rigid_pressure,
)
from .soft_ehl import (
    C_IE,
    K_C_IE,
    K_MIN_IE,
    LITERATURE,
    REFERENCE_TABLE,
    film_thickness_ie,
    film_thickness_reference,
    hamrock_ie_min_film,
    ie_power_law,
    literature_groups,
    moes_central_film,
    solve_dimless,
    solve_smooth_line_contact,
    speed_parameter,
)
from .squeeze import (
    SQUEEZE_CYLINDER_COEFF,
    squeeze_film_cylinder,
    squeeze_film_strip,
    squeeze_load_cylinder,
    squeeze_load_cylinder_finite,
    squeeze_load_strip,
    squeeze_pressure_cylinder,
    squeeze_pressure_strip,
    squeeze_rate_cylinder,
    squeeze_time_constant_cylinder,
    squeeze_time_cylinder,
)

__all__ = [
    "C_HALF_SOMMERFELD", "C_IE", "C_REYNOLDS", "K_C_IE", "K_MIN_IE", "K_REYNOLDS", "LITERATURE",
    "RATIO_REYNOLDS_HALF_SOMMERFELD", "REFERENCE_TABLE", "SQUEEZE_CYLINDER_COEFF", "TAN_THETA_C", "THETA_C",
    "film_thickness_ie", "film_thickness_reference", "hamrock_ie_min_film", "hertz_displacement_rel", "hertz_gap",
    "hertz_half_width", "hertz_mean_pressure", "hertz_peak_pressure", "hertz_pressure", "ie_power_law",
    "literature_groups", "log_kernel_integral", "martin_constants", "martin_constants_quadrature", "mean_speed",
    "moes_central_film", "rigid_flux", "rigid_friction", "rigid_load", "rigid_max_pressure", "rigid_min_film",
    "rigid_outlet", "rigid_pressure", "solve_dimless", "solve_smooth_line_contact", "speed_parameter",
    "squeeze_film_cylinder", "squeeze_film_strip", "squeeze_load_cylinder", "squeeze_load_cylinder_finite",
    "squeeze_load_strip", "squeeze_pressure_cylinder", "squeeze_pressure_strip", "squeeze_rate_cylinder",
    "squeeze_time_constant_cylinder", "squeeze_time_cylinder",
]
