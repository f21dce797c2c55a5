"""Numbers we compare against: the thesis' tables and the calibration of SPEC §6.

The thesis' figures are lost, its tables survive (SPEC §4). SPEC §6 adds what a throwaway
prototype of the same environment measured on a 2-core machine; it is a sanity check, not a
target.
"""

from __future__ import annotations

import pandas as pd

PROTOTYPE_REFERENCE_POLICIES = pd.DataFrame(
    [
        ("uniformly random", "9–11 %", "931–939"),
        ("best constant action", "90 % with (1, 0.37)", "≈ 400–500"),
        ("Jacobian controller", "100 %", "58"),
    ],
    columns=["policy", "prototype success (SPEC §6)", "prototype mean steps (SPEC §6)"],
)
