"""The paper's numbers (Hammami et al.) that our results are compared with, with where they are.

Layer: jobs (the paper job). Uses: nothing of the project.
"""

from __future__ import annotations

#: The paper's operating speed (rpm); the rig's constants (Table 2) are b2b_planetary's DEFAULT_RIG.
SPEED_RPM = 1500.0

#: §4.1.1: carrier frequency and period, mesh frequency at 1500 rpm.
FC_HZ = 4.93
TC_S = 0.2027
FM_HZ = 320.66

#: Fig. 8 (and Fig. 14 labels): the largest line near 1, 2, 3 × fm at 100 N·m.
LARGEST_NEAR_HARMONIC_HZ = {1: 325.6, 2: 636.4, 3: 962.0}
#: Fig. 8: the other labelled lines, by harmonic.
OTHER_LINES_HZ = {
    1: (310.9, 296.2, 281.5, 340.2, 354.9, 369.6),
    2: (651.1, 665.8, 680.5, 695.2),
    3: (949.8, 974.2),
}
#: Fig. 7: peak ring acceleration over one carrier period at 100 N·m (m/s²).
PEAK_ACCEL_SIM = (20.0, -20.0)
PEAK_ACCEL_EXP = (16.6, -12.12)
#: Fig. 11 (words, §4.1.2): the spectral weight moves from 1×fm to 2×fm as the load grows.
LOADS_NM = (100.0, 300.0, 500.0, 700.0, 900.0)
#: Fig. 14 (§4.2): the dominant line of the variable-load run is the carrier harmonic nearest 2·fm.
VARIABLE_LOAD_DOMINANT_HZ = 636.4
#: Figs. 5-6 at 100 N·m (read off the axes, docs/model.md): stiffness ranges (N/m).
STIFFNESS_RANGE_SUN_PLANET = (2.7e8, 5.2e8)
STIFFNESS_RANGE_RING_PLANET = (3.8e8, 7.5e8)
