"""Press the pad of ``press-box`` into its soft box and print the box's effective stiffness.

Run: ``python tools/measure_box_stiffness.py`` (after ``pip install -e .``); the numbers are the
ones in ``docs/station_layout.md``. The measurement itself is
``box_press``.
"""

from __future__ import annotations

import numpy as np
from box_press import fit_stiffness, press_box

from coupled_dmp.station.scenario import load_scenario


def main() -> None:
    """Prints the measured stiffness and a few samples of the press."""
    scenario = load_scenario("press-box")
    record = press_box(scenario)
    stiffness, offset = fit_stiffness(record)
    box = scenario.boxes["box"]
    print(f"box {box.size_xyz_m} m, modulus {box.hydroelastic_modulus_pa:g} Pa, "
          f"tool {scenario.arms['left'].tool}")
    print(f"box top at rest {record.box_top_rest_m:.5f} m")
    print(f"effective stiffness {stiffness:.4g} N/m (zero-force depth {offset * 1e3:.3f} mm)")
    for low, high in ((2.0, 10.0), (10.0, 20.0), (20.0, 35.0)):
        print(f"  local slope {low:4.0f}-{high:4.0f} N: {fit_stiffness(record, (low, high))[0]:.4g}"
              " N/m")
    contact = np.abs(record.contact_force_n) > 1.0
    ratio = record.wrist_force_n[contact] / record.contact_force_n[contact]
    print(f"wrist / contact force: {ratio.min():.4f} .. {ratio.max():.4f}")
    for index in range(0, record.time_s.size, record.time_s.size // 10):
        print(f"  t={record.time_s[index]:.3f} s depth={record.penetration_m[index] * 1e3:7.3f} mm"
              f" wrist={record.wrist_force_n[index]:7.3f} N contact="
              f"{record.contact_force_n[index]:7.3f} N")


if __name__ == "__main__":
    main()
