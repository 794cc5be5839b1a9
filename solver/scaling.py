"""The scaling laws' public face: ``solver.scaling`` keeps its names.

The implementation is :mod:`solver.laws.scaling`; code inside the project imports that
module (numba's cache dependencies stamp the file that holds the kernels)."""

from solver.laws.scaling import (
    COEFF_MAX,
    CORRECTION_LEVELS,
    DATA_DIR,
    EXPERIMENTAL,
    NUMERICAL,
    CollapseReport,
    ScalingCoefficients,
    added_mass_factor,
    fit_coefficients,
    gamma,
    get_coefficients,
    phi2,
    power_coefficient,
    power_law_x,
    power_law_x_nb,
    scaling_terms,
    theodorsen,
    thrust_coefficient,
    thrust_law,
    thrust_law_nb,
)

__all__ = [
    "COEFF_MAX",
    "CORRECTION_LEVELS",
    "DATA_DIR",
    "EXPERIMENTAL",
    "NUMERICAL",
    "CollapseReport",
    "ScalingCoefficients",
    "added_mass_factor",
    "fit_coefficients",
    "gamma",
    "get_coefficients",
    "phi2",
    "power_coefficient",
    "power_law_x",
    "power_law_x_nb",
    "scaling_terms",
    "theodorsen",
    "thrust_coefficient",
    "thrust_law",
    "thrust_law_nb",
]
