"""The numpy core alone: one DOF moving onto a virtual surface, learning to touch it lightly.

Run it with::

    python examples/core_1dof_contact.py                 # a table of the peak force per epoch
    python examples/core_1dof_contact.py --epochs 8 --json

What happens (Gams et al., IROS 2013, Sec. II-III; units m, s, N along one vertical axis):

1. A DMP is fitted to a minimum-jerk demonstration from 1.35 m down to 1.0 m in 5 s.
2. A virtual elastic surface at 1.08 m (k = 1000 N/m, Eq. 10) lies in the way, so the
   uncoupled motion would end 8 cm inside it.
3. The measured force is fed back at the velocity level (Eq. 9), C_v = c F with c = 0.5 m/N,
   through ``ForceCoupling``: the DMP stops at the surface, pressing with about 1.9 N.
4. An ``ILCMemory`` adds a learned feed-forward F_c(x) over the phase x (Eq. 22,
   C = c e + F_c(x) with e = F - F_d and F_d = 0), refitted after every epoch, so that the
   peak force falls from epoch to epoch.

Only ``coupled_dmp.controllers`` is used, which imports no Drake; the last line printed says
whether ``pydrake`` was imported (it must not be).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from coupled_dmp.controllers import (
    DMP,
    ForceCoupling,
    ILCMemory,
    check_gains,
    minimum_jerk,
    virtual_environment_force,
)

START_M, GOAL_M, DURATION_S = 1.35, 1.0, 5.0  # the demonstration: 1.35 m -> 1.0 m in 5 s
SURFACE_M = 1.08  # top of the virtual surface (m); free space above it
STIFFNESS_N_PER_M = 1000.0  # k of Eq. (10)
C_M_PER_N = 0.5  # force gain c of Eqs. (9) and (22)
DESIRED_FORCE_N = 0.0  # F_d: touch the surface as lightly as possible


def fit_demonstration(dt: float = 0.001) -> DMP:
    """A one-DOF DMP fitted to the minimum-jerk path START_M -> GOAL_M (m) in DURATION_S (s),
    sampled every ``dt`` (s); the DMP's tau becomes the demonstration's duration."""
    t = np.arange(0.0, DURATION_S + dt / 2, dt)
    y, yd, ydd = minimum_jerk(START_M, GOAL_M, DURATION_S, t)
    return DMP(n_dofs=1, n_kernels=30).fit(t, y, yd, ydd)


def run_epoch(dmp: DMP, coupling: ForceCoupling, memory: ILCMemory, dt: float,
              n_steps: int) -> dict[str, float]:
    """One repetition of the closed loop, recording the ILC's samples on the way.

    Per controller sample k (period ``dt``, s): the virtual surface's force F_k (N, along +y,
    pushing the tool up) at the position y_k (m); the error e_k = F_k - F_d with F_d = 0; the
    coupling held over step k, C_v = c e_k (``ForceCoupling``, velocity level) plus the learned
    F_c(x_k) (m) of Eq. (22); the memory records (x_k, e_k) for its update after the epoch.

    Returns the epoch's peak force (N), final position (m) and final force (N).
    """
    dmp.reset()
    coupling.reset()
    peak = 0.0
    force = 0.0
    for _ in range(n_steps):
        force = virtual_environment_force(float(dmp.y[0]), SURFACE_M, STIFFNESS_N_PER_M)
        peak = max(peak, force)
        error = force - DESIRED_FORCE_N  # e = F - F_d (Eq. 24, signed as in controllers.ilc)
        velocity_coupling, _ = coupling(error, dt)  # C_v = c e, Eq. (9)
        feedforward = memory.learned(float(dmp.x))  # F_c(x), learned in earlier epochs
        memory.record(dmp.x, error)
        dmp.step(dt, velocity_coupling=velocity_coupling + feedforward)
    final_y = float(dmp.y[0])
    final_force = virtual_environment_force(final_y, SURFACE_M, STIFFNESS_N_PER_M)
    memory.update()  # F_c,i = Q (F_c,i-1 + L c e_i-1(k+1)): the P-type update of ilc.py
    return {"peak_force_N": max(peak, final_force), "final_y_m": final_y,
            "final_force_N": final_force}


def main(argv: list[str] | None = None) -> int:
    """Run the epochs and print the peak force (N) of each; ``--json`` prints one JSON document
    instead of the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=6, help="repetitions (default 6)")
    parser.add_argument("--dt", type=float, default=0.002, help="controller period in s")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)

    dmp = fit_demonstration()
    # Refuse gains whose sampled loop would be unstable at this controller period (Appendix).
    check_gains(dmp.alpha_z, dmp.beta_z, dmp.tau, C_M_PER_N, STIFFNESS_N_PER_M, 0.0,
                dt=args.dt, scheme="velocity", coupled_pair=False)
    coupling = ForceCoupling(C_M_PER_N, level="velocity")
    memory = ILCMemory(1, n_kernels=30, alpha_x=dmp.alpha_x, q=0.99, l=1.0, c=C_M_PER_N)
    # Run a little past tau so that the contact force has settled at the end of each epoch.
    n_steps = round(1.2 * DURATION_S / args.dt)

    epochs = [run_epoch(dmp, coupling, memory, args.dt, n_steps) for _ in range(args.epochs)]
    drake_imported = "pydrake" in sys.modules
    if args.json:
        print(json.dumps({"epochs": epochs, "pydrake_imported": drake_imported,
                          "surface_m": SURFACE_M, "dt_s": args.dt}))
    else:
        print(f"surface at {SURFACE_M} m, k = {STIFFNESS_N_PER_M:g} N/m, c = {C_M_PER_N} m/N")
        for number, epoch in enumerate(epochs, start=1):
            print(f"epoch {number}: peak force {epoch['peak_force_N']:.3f} N, "
                  f"final y {epoch['final_y_m']:.4f} m")
        print(f"pydrake imported: {drake_imported}")
    return 1 if drake_imported else 0


if __name__ == "__main__":
    sys.exit(main())
