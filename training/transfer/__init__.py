"""``swimenv transfer``: a surrogate-trained policy on the BEM, next to the BEM's own best gait.

The policy (a trained run folder, or a PPO trained here on the surrogate with the project's
hyperparameters, or any agent with ``predict(obs)``) swims each target speed in
``gym.make(ENV_ID, backend="bem", resolution=..., target_speed=U_t, initial_speed=U_t)``
for ``cycles`` cycles; its settled speed and power are the means over the last ``settle``
cycles, next to the scaling-law prediction for the gait it chose (``info["predicted_*"]``).

The BEM's own best gait comes from a small search that uses the exact time-scale
invariance of the self-propelled problem: with the mesh, m*, Li and the steps per cycle
fixed, scaling f by lambda scales the whole solution (U by lambda, forces by lambda^2,
power by lambda^3). So one BEM run to cruise per amplitude, at any frequency, gives the
cruise reduced frequency k_BEM(A*) = f c / U and the power constant P_hat(A*) = P / U^3
(equivalently the efficiency eta = D U / P). For a target U_t the gait of amplitude A*
needs f = k_BEM(A*) U_t / c, feasible if inside ``frequency_range``, and costs
P = P_hat(A*) U_t^3; the best gait is the feasible A* of least power, with k and
log P_hat interpolated (PCHIP) between the grid amplitudes (the grid-only best is reported
too). One extra run at another frequency checks the invariance (speed ratio = frequency
ratio, power ratio = its cube). Every BEM cruise and every policy episode is cached as its
own JSON file under ``<out>/cache``, so a rerun skips the finished ones.

The package: :mod:`~training.transfer.study` (BEM cruises, invariance check, the
per-amplitude table, the cache), :mod:`~training.transfer.search` (the best-gait search),
:mod:`~training.transfer.policy` (the policy and its episodes),
:mod:`~training.transfer.run` (:class:`TransferSettings` and :func:`run_transfer`),
:mod:`~training.transfer.report` (tables, figure), :mod:`~training.transfer.cli`.

    swimenv transfer runs/ppo/PitchingSwimmer-v0_1 --out runs/transfer
"""

from training.transfer.cli import register
from training.transfer.policy import policy_episode
from training.transfer.report import plot_transfer, print_transfer
from training.transfer.run import AMPLITUDES, TransferSettings, run_transfer
from training.transfer.search import N_FINE, best_gait
from training.transfer.study import bem_cruise, cruise_table, invariance_check

__all__ = [
    "AMPLITUDES",
    "N_FINE",
    "TransferSettings",
    "best_gait",
    "bem_cruise",
    "cruise_table",
    "invariance_check",
    "plot_transfer",
    "policy_episode",
    "print_transfer",
    "register",
    "run_transfer",
]
