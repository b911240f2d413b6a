"""The paper's load cases and results (Magri et al. 2024, Tables 4-7), typed in from the text.

Loads are in the paper's units (N, N*m); application points and rack travel in mm (Table 5).
"""
import numpy as np

CHANNELS = ("dCamber_deg", "dSWA_deg", "dToe_deg", "dX_mm", "dY_mm", "dZ_mm")

# N: (Fx, Fy, Fz N, Mx, My, Mz N*m, application point [x, y, z] mm, dRack mm)
# Case 5 (traction) is applied as the force at the contact patch plus My = Fx * 320 mm =
# 1004.544 N*m, exactly the way Table 4 writes case 7. Read literally, Table 5 puts case 5 at
# Z = 320 mm with My = 0; that reading misses Table 7's dSWA by 12 % and Table 6's by 11 %,
# while this one agrees with both to 0.01 deg (see test_paper_tables.py).
LOAD_CASES = {
    1: (0, 0, 4709, 0, 0, 0, (0, 750, 0), 0),
    2: (0, 0, 7063.5, 0, 0, 0, (0, 750, 0), 0),
    3: (-2550.6, 0, 5422, 0, 0, 0, (0, 750, 0), 0),
    4: (-4080.96, 0, 5850, 0, 0, 0, (0, 750, 0), 0),
    5: (3139.2, 0, 4138, 0, 1004.544, 0, (0, 750, 0), 0),
    6: (0, -4630, 6867, 0, 0, 92.6, (0, 750, 0), -20),
    7: (3139.2, -4630, 4345, 0, 1004.544, 92.6, (0, 750, 0), -20),
    8: (-4080.96, -4630, 8009, 0, 0, 92.6, (0, 750, 0), -20),
    9: (-8161.92, 0, 7563, 0, 0, 0, (0, 750, 0), 0),
    10: (0, -7500, 4709, 0, 0, 0, (0, 750, 200), 0),
}

# Table 6: the paper's own model. Columns as CHANNELS.
TABLE6 = np.array([
    [-0.75, -1.33, 0.28, -1.28, 1.57, 4.69],
    [-1.21, -1.16, 1.82, -0.52, -0.95, 69.41],
    [-1.49, -5.72, 0.15, -6.42, 3.54, 22.07],
    [-1.98, -8.33, -0.05, -9.73, 4.23, 33.04],
    [-0.63, -1.26, 1.26, 4.02, 0.40, -9.18],
    [-0.91, -1.04, 9.00, 11.76, -6.71, 70.52],
    [-0.17, -0.77, 8.16, 16.10, -5.11, -9.38],
    [-2.14, -8.50, 6.33, -1.16, -11.86, 109.51],
    [-3.80, -15.32, -1.39, -20.33, 1.84, 80.44],
    [0.99, 0.00, -1.68, -0.57, -5.27, -17.45],
])

# Table 7: Simscape Multibody.
TABLE7 = np.array([
    [-0.75, -1.32, 0.28, -1.27, 1.59, 4.97],
    [-1.22, -1.14, 1.83, -0.57, -1.00, 69.84],
    [-1.48, -5.62, 0.11, -6.43, 3.50, 22.27],
    [-1.96, -8.17, -0.12, -9.75, 4.16, 33.09],
    [-0.63, -1.27, 1.27, 4.04, 0.44, -8.90],
    [-0.80, -0.95, 8.49, 11.05, -6.57, 70.27],
    [-0.11, -0.75, 7.84, 15.68, -5.10, -9.88],
    [-2.02, -8.17, 5.90, -1.70, -11.25, 107.61],
    [-3.74, -14.91, -1.52, -20.27, 1.98, 78.52],
    [1.02, 0.03, -1.89, -0.85, -5.36, -18.23],
])

# Table 8: the paper's nRMSE of Table 6 against Table 7, percent.
TABLE8_NRMSE_PCT = np.array([3.7, 2.9, 5.9, 3.3, 4.0, 1.7])


def nrmse_pct(values, reference):
    """Per-channel RMSE / RMS of the reference values, percent (the definition that reproduces Table 8)."""
    values = np.asarray(values, float)
    reference = np.asarray(reference, float)
    return 100 * np.sqrt(((values - reference) ** 2).mean(axis=0)) / np.sqrt((reference ** 2).mean(axis=0))


def load_case(model, n):
    from virtual_kc import LoadCase
    fx, fy, fz, mx, my, mz, at, rack = LOAD_CASES[n]
    return LoadCase.at_wheel(model, (fx, fy, fz), (1e3 * mx, 1e3 * my, 1e3 * mz), at=list(at), rack_mm=rack)
