"""The paper's validation data: Tables 4-8 on the linear double wishbone (config/double_wishbone.yaml)."""
import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from paper_data import CHANNELS, LOAD_CASES, TABLE6, TABLE7, TABLE8_NRMSE_PCT, load_case, nrmse_pct


@pytest.fixture(scope="module")
def model():
    return load_model("double_wishbone.yaml")


@pytest.fixture(scope="module")
def computed(model):
    rows = []
    for n in LOAD_CASES:
        r = solve(model, load_case(model, n))
        assert r.converged, (n, r.message)
        rows.append([r.channels[c] for c in CHANNELS])
    return np.array(rows)


def test_table8_definition_reproduces_the_paper():
    """nRMSE = RMSE / RMS(reference) turns Tables 6 and 7 into Table 8. The tables are printed to
    0.01, which on camber values below 1 deg moves the result by up to 0.2 percentage points."""
    np.testing.assert_allclose(nrmse_pct(TABLE6, TABLE7), TABLE8_NRMSE_PCT, atol=0.2)


def test_against_simscape_table7_and_paper_table6(computed, capsys):
    n7 = nrmse_pct(computed, TABLE7)
    n6 = nrmse_pct(computed, TABLE6)
    with capsys.disabled():
        print("\n  N  channel      virtual_kc   Table 6 (paper)  Table 7 (Simscape)")
        for i, n in enumerate(LOAD_CASES):
            for j, c in enumerate(CHANNELS):
                print(f" {n:2d}  {c:12s} {computed[i, j]:10.2f} {TABLE6[i, j]:12.2f} {TABLE7[i, j]:14.2f}")
        print("  nRMSE % vs Table 7:", dict(zip(CHANNELS, np.round(n7, 2))))
        print("  nRMSE % vs Table 6:", dict(zip(CHANNELS, np.round(n6, 2))))
        print("  paper's Table 8 (Table 6 vs 7):", dict(zip(CHANNELS, TABLE8_NRMSE_PCT)))
    assert np.all(n7 <= 2.0), n7
    assert np.all(n6 <= 5.0), n6
    # better than the paper's own model on every channel
    assert np.all(n7 < TABLE8_NRMSE_PCT), (n7, TABLE8_NRMSE_PCT)


def test_case5_reading(model):
    """Case 5 as force at the contact patch + My = Fx * 320 mm agrees with both tables; the literal
    Table 5 reading (force at Z = 320 mm, no moment) misses the side view angle by > 10 %."""
    as_case7 = solve(model, load_case(model, 5)).channels
    literal = solve(model, LoadCase.at_wheel(model, (3139.2, 0, 4138), at=[0, 750, 320])).channels
    assert abs(as_case7["dSWA_deg"] - TABLE7[4, 1]) < 0.03
    assert abs(literal["dSWA_deg"] - TABLE7[4, 1]) > 0.1


def test_spring_preload_sensitivity(model):
    """N1's dZ is very sensitive to the unstated preload: about 1.8 mm per 100 N (the fit's evidence)."""
    from virtual_kc.model import model_from_text
    text = model.source_text
    assert "force_N: 7200" in text
    dz = []
    for pre in (7100, 7200, 7300):
        m = model_from_text(text.replace("force_N: 7200", f"force_N: {pre}"))
        dz.append(solve(m, load_case(m, 1)).channels["dZ_mm"])
    slope_per_100N = (dz[0] - dz[2]) / 2
    assert 1.5 < slope_per_100N < 2.1, dz
    # 7200 N is the best of the three against Table 7's dZ column... for case 1 as well
    assert abs(dz[1] - TABLE7[0, 5]) < abs(dz[0] - TABLE7[0, 5])
