#!/usr/bin/env python3
"""Make the example's "measured" K&C tests: what a rig would have measured on a car that differs
from the paper's double wishbone (config/double_wishbone.yaml) in nine parameters.

    python examples/correlation/make_measured.py [--out DIR]

The true car is the paper's corner with the values of TRUTH for the factors of parameters.yaml.
Five tests run on it as loops (the bundled bounce, lateral, longitudinal_braking, aligning_torque
and steer sequences, each up and back down), and every wheel channel gets seeded gaussian noise of
0.01 mm, 0.002 deg and 2 N. Written to DIR/measured/ (default: beside this script) in virtual_kc's
own names, plus vendor-style copies of the lateral and aligning torque tests in the names of an
SPMM-style export (spmm_map.yaml): forces in N, displacements zeroed at the first sample, lateral
quantities positive outward. Deterministic: the same files every time (tests check it).
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path
from types import SimpleNamespace

from virtual_kc import load_model
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.measurement.synthetic import synthetic_test, write_measured_csv
from virtual_kc.model.yamlio import Field, parse_yaml_text
from virtual_kc.study.evaluate import VariantBuilder
from virtual_kc.study.spec import parse_factors

HERE = Path(__file__).resolve().parent
TRUTH = {"chassis_x": 1.3, "chassis_y": 0.8, "wheel_xyz": 1.25, "spring.rate_scale": 1.1,
         "trackrod.rate_scale": 0.7, "TRc.z_mm": 1.5, "TRw.z_mm": -1.2, "LAW.z_mm": 2.0,
         "spring.preload_offset_N": 300.0}
TESTS = ("bounce", "lateral", "longitudinal_braking", "aligning_torque", "steer")
NOISE = {"mm": 0.01, "deg": 0.002, "N": 2.0}
# virtual_kc channel -> (SPMM-style column, outward): see spmm_map.yaml
SPMM = {"Fx_N": ("FrontLHwheelForceXN", False), "Fy_N": ("FrontLHwheelForceYN", True),
        "Fz_N": ("FrontLHwheelForceZN", False), "Mz_Nm": ("FrontLHwheelMomentZNm", False),
        "dX_mm": ("FrontLHwheelcentreXdispmm", False), "dY_mm": ("FrontLHwheelcentreYdispmm", True),
        "dZ_mm": ("FrontLHwheelcentreZdispmm", False), "dToe_deg": ("FrontLHwheeltoeindeg", False),
        "dCamber_deg": ("FrontLHwheelcamberdeg", False)}


def true_model():
    """The paper's double wishbone with the TRUTH values of the parameters.yaml factors."""
    model = load_model("double_wishbone")
    text = (HERE / "parameters.yaml").read_text()
    factors, rod_parts = parse_factors(Field(parse_yaml_text(text, "parameters.yaml"), "parameters.yaml", 1, ""), model)
    values = [TRUTH[f.name] for f in factors]
    return VariantBuilder(SimpleNamespace(model=model, factors=factors, rod_parts=rod_parts)).build(values)


def write_spmm(test, path: Path) -> None:
    """An SPMM-style copy of a single-corner test (left wheel): every mapped column, displacements
    zeroed at the first sample, Y positive outward (the left wheel's outward is +Y)."""
    cols = {"Time_s": test.time_s}
    for vk, (name, _outward) in SPMM.items():
        src = test.inputs if vk in test.inputs or vk[0] in "FM" else test.channels
        y = src.get(vk)
        if y is None:
            y = 0.0 * test.time_s
        if vk.startswith("d"):
            y = y - y[0]
        cols[name] = y
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(list(cols))
        for k in range(test.n_samples):
            w.writerow([repr(float(v[k])) for v in cols.values()])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="folder that gets measured/ (default: beside this script)")
    args = ap.parse_args(argv)
    out = Path(args.out) / "measured"
    out.mkdir(parents=True, exist_ok=True)
    truth = true_model()
    for seed, name in enumerate(TESTS):
        test = synthetic_test(truth, load_sequence(name), noise=NOISE, seed=seed, name=name)
        write_measured_csv(test, out / f"{name}.csv")
        if name in ("lateral", "aligning_torque"):
            write_spmm(test, out / f"{name}_spmm.csv")
        print(f"{out / name}.csv: {test.n_samples} samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
