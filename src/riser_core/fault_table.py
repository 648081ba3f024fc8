"""The fault table's layout: what riser_core.faults writes (one row per fault) and the kernels read, the sensor
side in riser_core.fault_kernels (numba) and the thruster side in riser_core.faults (plain Python); apart from
both, so that neither imports the other for it."""
from __future__ import annotations

import numpy as np

# type -> (kind id, its parameter or None)
SENSOR_TYPES = {"off": (0, None), "stuck": (1, None), "bias": (2, "value"), "scale": (3, "factor"),
                "noise": (4, "std"), "delay": (5, "samples"), "intermittent": (6, "probability")}
THRUSTER_TYPES = {"stuck": (10, None), "loss": (11, "fraction"), "off": (12, None)}
K_OFF, K_STUCK, K_BIAS, K_SCALE, K_NOISE, K_DELAY, K_INTERMITTENT = range(7)
K_T_STUCK, K_T_LOSS, K_T_OFF = 10, 11, 12
NEVER = np.iinfo(np.int64).max // 2  # k_end of a fault without an end

# the fault table's columns
F_TARGET, F_KIND, F_K0, F_K1, F_PARAM = range(5)
N_COLS = 5
