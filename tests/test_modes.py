"""Natural frequencies and mode shapes (virtual_kc/kc/modes.py), checked against physics:

- one rigid body on one linear bushing at its centre of mass: the six closed-form frequencies
  sqrt(k/m), sqrt(k_r/J), to 1e-6; the same body on three tilted, offset bushings with a full
  inertia tensor against an independent 6x6 assembly (K = sum B^T k B, M about the reference);
- the paper's double wishbone with only the upright massive: the vertical mode within 3 % of
  sqrt(wheel rate / mass), the wheel rate fitted by the bounce sequence itself;
- M symmetric, positive definite on the massive unknowns, with exactly the expected null space,
  and equal to the kinetic energy of velocities obtained by differentiating positions;
- K symmetric for conservative elements, non-symmetric (and said so) under a fixed-direction moment;
- frequencies independent of the order of the elements and of the reference points;
- static condensation equals the limit of vanishing mass; mass normalisation; energy fractions;
- a model without masses and bad inertia blocks are one-line ConfigErrors.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
import scipy.linalg

from virtual_kc import LoadCase, PointLoad, load_model, solve
from virtual_kc.errors import ConfigError
from virtual_kc.analysis.modes import (N_PER_MM_TO_KG_PER_S2, generalised_stiffness, mass_matrix, modal_action, modes,
                                 rate_matrix)
from virtual_kc.kc.rows import row_of, summary_from_rows
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_results, iter_steps
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.model.loading import model_from_text
from virtual_kc.model.rotations import matrix_from_angles

DEG = 180.0 / np.pi  # N*mm/deg -> N*mm/rad

ONE_BODY = """
name: one_body
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left
hardpoints:
  G: [10, 700, 300]
  CP: [10, 700, 0]
bodies:
  block:
    points: [G, CP]
    inertia: {mass_kg: 20, centre_of_mass: G, inertia_kgmm2: {xx: 4.0e5, yy: 6.0e5, zz: 5.0e5}}
bushings:
  mount: {connects: [chassis, block], at: G, stiffness: {x: 1000, y: 2000, z: 3000, rx: 1500, ry: 3000, rz: 2000}}
wheel: {carrier: block, centre: G, contact_patch: CP}
"""

THREE_MOUNTS = """
name: three_mounts
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left
hardpoints:
  A: [100, 600, 250]
  B: [-150, 620, 280]
  C: [20, 800, 150]
  CP: [0, 750, 0]
bodies:
  block:
    points: [A, B, C, CP]
    reference: B
    inertia:
      mass_kg: 17.5
      centre_of_mass: [12, 690, 240]
      inertia_kgmm2: {principal: [3.0e5, 5.0e5, 6.5e5], axes_deg: [10, -20, 35]}
bushing_types:
  m1: {x: 800, y: 1500, z: 2500, rx: 900, ry: 4000, rz: 2000}
  m2: {x: 1200, y: 700, z: 1800, rx: 3000, ry: 500, rz: 1500}
bushings:
  A: {connects: [chassis, block], at: A, stiffness: m1, orientation_deg: [15, 0, -30]}
  B: {connects: [chassis, block], at: B, stiffness: m2, orientation_deg: [0, 25, 10]}
  C: {connects: [block, chassis], at: C, stiffness: m1}
wheel: {carrier: block, centre: A, contact_patch: CP}
"""


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _only_massive(model, names):
    ents = tuple(e if e.name in names else dataclasses.replace(e, inertia=None) for e in model.entities)
    return dataclasses.replace(model, entities=ents)


@pytest.fixture(scope="module")
def dw():
    return load_model("double_wishbone.yaml")


@pytest.fixture(scope="module")
def dw_static(dw):
    r = solve(dw, LoadCase.at_wheel(dw, (0.0, 0.0, 4709.0)))
    assert r.converged
    return r


# -- one rigid body -----------------------------------------------------------------------------
def test_one_body_on_one_bushing_matches_the_closed_form_frequencies():
    m = model_from_text(ONE_BODY)
    mr = modes(solve(m, LoadCase.zero()))
    k = np.array([1000, 2000, 3000, 1500 * DEG, 3000 * DEG, 2000 * DEG]) * N_PER_MM_TO_KG_PER_S2
    inert = np.array([20, 20, 20, 4e5, 6e5, 5e5])
    exact = np.sqrt(k / inert) / (2 * np.pi)
    order = np.argsort(exact)
    np.testing.assert_allclose(mr.frequencies_Hz, exact[order], rtol=1e-6)
    # each mode is one pure direction: all of its kinetic energy and strain energy there
    dirs = ("x", "y", "z", "rx", "ry", "rz")
    for i, j in enumerate(order):
        assert mr.kinetic[i, 0, j] == pytest.approx(1.0, abs=1e-9)
        assert mr.strain[i, mr.strain_labels.index(f"mount {dirs[j]}")] == pytest.approx(1.0, abs=1e-9)
        assert mr.descriptions[i].startswith(f"block {dirs[j]} 100 %")
    assert "longitudinal compliance" in mr.descriptions[list(order).index(0)]
    assert abs(mr.geometric).max() < 1e-9  # no preload, no load: all stiffness is elastic


def test_one_body_on_three_tilted_bushings_matches_an_independent_assembly():
    m = model_from_text(THREE_MOUNTS)
    mr = modes(solve(m, LoadCase.zero()))
    body = m.entities[0]
    ref = m.hardpoints[body.reference]
    K = np.zeros((6, 6))
    for b in m.bushings:
        E = b.orientation
        r = b.position_mm - ref
        B = np.zeros((6, 6))
        B[:3, :3] = E.T
        B[:3, 3:] = -E.T @ _skew(r)
        B[3:, 3:] = E.T
        k = np.array([c.slope_at_zero() for c in b.curves]) * np.array([1, 1, 1, DEG, DEG, DEG])
        K += B.T @ np.diag(k) @ B  # the side order (chassis first or second) does not matter at rest
    mp = body.inertia
    c = mp.centre_of_mass_mm - ref
    M = np.zeros((6, 6))
    M[:3, :3] = mp.mass_kg * np.eye(3)
    M[:3, 3:] = -mp.mass_kg * _skew(c)
    M[3:, :3] = mp.mass_kg * _skew(c)
    M[3:, 3:] = mp.inertia_kgmm2 + mp.mass_kg * (c @ c * np.eye(3) - np.outer(c, c))
    w2 = scipy.linalg.eigh(K * N_PER_MM_TO_KG_PER_S2, M, eigvals_only=True)
    np.testing.assert_allclose(mr.frequencies_Hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(mr.mass, M, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(mr.stiffness, K, rtol=1e-9, atol=1e-6 * np.abs(K).max())


def test_tyre_rate_adds_to_the_vertical_stiffness():
    m = model_from_text(ONE_BODY)
    r = solve(m, LoadCase.zero())
    # the contact patch is 300 mm below the centre of mass: a tyre there also couples the rotations;
    # the independent answer is the 6x6 problem with the tyre's k n n^T at the patch added
    kt = 250.0
    mr = modes(r, tyre_rate_N_per_mm=kt)
    base = modes(r)
    arm = m.hardpoints["CP"] - m.hardpoints["G"]
    Bt = np.hstack([np.eye(3), -_skew(arm)])[2]  # vertical displacement of CP per unknown
    K = base.stiffness + kt * np.outer(Bt, Bt)
    w2 = scipy.linalg.eigh(K * N_PER_MM_TO_KG_PER_S2, base.mass, eigvals_only=True)
    np.testing.assert_allclose(mr.frequencies_Hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-6)
    assert "tyre" in mr.strain_labels
    iz = int(np.argmax(mr.kinetic[:, 0, 2]))
    assert mr.frequencies_Hz[iz] == pytest.approx(np.sqrt((3000 + kt) * 1e3 / 20) / (2 * np.pi), rel=1e-6)


# -- the paper's double wishbone ------------------------------------------------------------------
def test_double_wishbone_vertical_mode_matches_the_bounce_wheel_rate(dw):
    seq = load_sequence("bounce")
    rows = [row_of(s) for s in iter_steps(dw, seq)]
    rate = summary_from_rows(rows, run_meta(dw, seq))["gradients"]["wheel_rate_N_per_mm"]["value"]
    upright_only = _only_massive(dw, {"upright"})
    design = next(res for spec, res, _ in iter_results(upright_only, seq) if spec.inputs["wheel_travel_mm"] == 0)
    mr = modes(design)
    mass = upright_only.entities[upright_only.entity_index("upright")].inertia.mass_kg
    expected = np.sqrt(rate * N_PER_MM_TO_KG_PER_S2 / mass) / (2 * np.pi)
    i = int(np.argmax(mr.kinetic[:, upright_only.entity_index("upright"), 2]))
    assert i == 0 and "vertical (wheel hop)" in mr.descriptions[0]
    assert mr.frequencies_Hz[0] == pytest.approx(expected, rel=0.03)
    # the arms and rods carry no mass: every one of their unknowns was condensed out
    assert len(mr.massless) == dw.n_unknowns - 6
    assert mr.strain[0, mr.strain_labels.index("spring axial")] > 0.5  # the spring carries the bounce
    # the rig's wheel pad became a dead load; a tyre instead adds its rate in parallel (wheel hop)
    kt = 100.0
    mt = modes(design, tyre_rate_N_per_mm=kt)
    i = int(np.argmax(mt.kinetic[:, upright_only.entity_index("upright"), 2]))
    assert mt.frequencies_Hz[i] == pytest.approx(np.sqrt((rate + kt) * N_PER_MM_TO_KG_PER_S2 / mass) / (2 * np.pi),
                                                 rel=0.03)
    assert mt.strain[i, mt.strain_labels.index("tyre")] > 0.5


def test_mass_matrix_is_symmetric_positive_definite_on_the_massive_unknowns(dw, dw_static):
    M = mass_matrix(dw, dw_static.x)
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    bodies = [i for e, ent in enumerate(dw.entities) if ent.kind == "body" for i in range(6 * e, 6 * e + 6)]
    np.linalg.cholesky(M[np.ix_(bodies, bodies)])  # raises unless positive definite
    w = np.linalg.eigvalsh(M)
    # null space: the spin of each spring rod (point masses at its two ends), nothing else
    assert np.sum(w < 1e-9 * w.max()) == len(dw.spring_rods)
    assert w.min() > -1e-9 * w.max()


def test_mass_matrix_is_the_kinetic_energy_of_differentiated_positions(dw, dw_static):
    _check_kinetic_energy(dw, dw_static.x)
    # a spring rod with its own rigid inertia besides the end masses
    text = dw.source_text.replace("end_masses_kg: [0.8, 0.8]", "end_masses_kg: [0.8, 0.8]\n    inertia: {mass_kg: 1.2, "
                                  "centre_of_mass: [10, 500, 440], inertia_kgmm2: {xx: 9.0e3, yy: 8.0e3, zz: 2.0e3}}")
    m = model_from_text(text)
    assert m.entities[m.entity_index("spring")].inertia.mass_kg == 1.2
    r = solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0)))
    _check_kinetic_energy(m, r.x)
    w = np.linalg.eigvalsh(mass_matrix(m, r.x))
    assert np.sum(w < 1e-9 * w.max()) == 1  # only the trackrod's spin is massless now


def _check_kinetic_energy(dw, x):
    """Independent of the rate matrix T and the velocity maps: positions of the centres of mass and
    rod end masses, and the rotation matrices, differentiated by the complex step along a random
    velocity; then 2 KE = sum m v^2 + w^T J w must equal udot^T M udot."""
    L = dw.layout
    rng = np.random.default_rng(1)
    nE = L.n_entities
    for _ in range(3):
        ud = rng.normal(size=x.shape) * np.r_[np.tile([1, 1, 1, 1e-2, 1e-2, 1e-2], nE), np.ones(L.n_rods)]
        h = 1e-30
        xc = x + 1j * h * ud
        ke2 = 0.0
        for e, ent in enumerate(dw.entities):
            mp = ent.inertia
            R = matrix_from_angles(xc[6 * e + 3: 6 * e + 6])
            centre = L.ref_mm[e] + xc[6 * e: 6 * e + 3]
            W = (R.imag / h) @ R.real.T
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            ke2 += w @ (R.real @ mp.inertia_kgmm2 @ R.real.T) @ w
            pts = [(mp.mass_kg, centre + R @ (mp.centre_of_mass_mm - L.ref_mm[e]))] if mp.mass_kg else []
            if ent.kind == "spring_rod" and any(mp.end_masses_kg):
                k = [s.name for s in dw.spring_rods].index(ent.name)
                s = dw.spring_rods[k]
                ua = xc[6 * nE + k]
                pts.append((mp.end_masses_kg[0], centre))
                pts.append((mp.end_masses_kg[1],
                            centre + (1 - ua / s.length_mm) * (R @ (dw.hardpoints[s.ends[1]] - L.ref_mm[e]))))
            for m, p in pts:
                v = p.imag / h
                ke2 += m * v @ v
        M = mass_matrix(dw, x)
        assert ud @ M @ ud == pytest.approx(ke2, rel=1e-10)


def test_rate_matrix_maps_angle_rates_to_the_angular_velocity():
    rng = np.random.default_rng(2)
    for _ in range(5):
        ang = rng.uniform(-0.4, 0.4, 3)
        rate = rng.normal(size=3)
        h = 1e-30
        R = matrix_from_angles(ang + 1j * h * rate)
        W = (R.imag / h) @ R.real.T
        np.testing.assert_allclose(rate_matrix(ang) @ rate, [W[2, 1], W[0, 2], W[1, 0]], rtol=1e-12, atol=1e-14)


def test_stiffness_is_symmetric_for_conservative_elements_and_not_under_a_fixed_moment():
    # translational springs only (three points, rotational rates zero), loaded by a force at the
    # contact patch: conservative, so K = -dQ/dU is a Hessian and symmetric, preload and all
    text = THREE_MOUNTS.replace("rx: 900, ry: 4000, rz: 2000", "rx: 0, ry: 0, rz: 0").replace(
        "rx: 3000, ry: 500, rz: 1500", "rx: 0, ry: 0, rz: 0")
    m = model_from_text(text)
    r = solve(m, LoadCase.at_wheel(m, (2000.0, -3000.0, 4000.0)))
    assert r.converged and np.abs(r.x[3:6]).max() > 1e-3  # really rotated and preloaded
    K = generalised_stiffness(m, r.x, modal_action(r))
    assert np.abs(K - K.T).max() < 1e-9 * np.abs(K).max()
    assert modes(r).asymmetry < 1e-10
    # the bushings' rotational law (moments of the X1Z2Y3 angles) is not conservative once twisted
    # and loaded: slightly non-symmetric, a second-order effect on the frequencies
    full = model_from_text(THREE_MOUNTS)
    rr_ = solve(full, LoadCase.at_wheel(full, (2000.0, -3000.0, 4000.0)))
    mr = modes(rr_)
    assert 1e-8 < mr.asymmetry < 1e-3 and mr.nonsymmetric_shift < 1e-6
    assert modes(solve(full, LoadCase.zero())).asymmetry < 1e-12  # unloaded: symmetric
    # a moment of fixed direction is not conservative: K is not symmetric, and the result says so
    r2 = solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4000.0), moment_Nmm=(3e5, -2e5, 4e5)))
    mr2 = modes(r2)
    assert mr2.asymmetry > 1e-6
    assert 0 < mr2.nonsymmetric_shift < 0.05


def test_design_state_stiffness_is_symmetric(dw):
    K = generalised_stiffness(dw, np.zeros(dw.n_unknowns), modal_action(solve(dw, LoadCase.zero())))
    assert np.abs(K - K.T).max() < 1e-9 * np.abs(K).max()


def test_frequencies_do_not_depend_on_element_order_or_reference_points(dw, dw_static):
    text = dw.source_text
    i0, i1 = text.index("\nbodies:\n"), text.index("\nspring_rods:\n")
    bodies = text[i0 + len("\nbodies:\n"): i1].strip("\n").split("\n")
    entries = ["\n".join(bodies[k: k + 2]) for k in range(0, len(bodies), 2)]  # two lines per body
    swapped = "\n".join(reversed(entries))
    swapped = swapped.replace("reference: UAW", "reference: WC").replace("reference: LAFc", "reference: LAW")
    other = model_from_text(text[: i0 + len("\nbodies:\n")] + swapped + "\n" + text[i1:])
    assert [e.name for e in other.entities][:3] == ["upright", "lower_arm", "upper_arm"]
    assert other.entities[0].reference == "WC"
    r = solve(other, LoadCase.at_wheel(other, (0.0, 0.0, 4709.0)))
    a, b = modes(dw_static), modes(r)
    np.testing.assert_allclose(b.frequencies_Hz, a.frequencies_Hz, rtol=1e-7)
    assert b.descriptions[:6] == a.descriptions[:6]


def test_condensation_is_the_limit_of_vanishing_mass(dw, dw_static):
    """Massless arms and rods condensed statically = the same elements with a vanishing mass."""
    ref = modes(dataclasses.replace(dw_static, model=_only_massive(dw, {"upright"})))
    assert ref.n_modes == 6
    eps = 1e-5  # kg (and kg*mm^2 per kg): the arms and rods 1e5 times lighter than the upright
    tiny = dataclasses.replace(dw, entities=tuple(
        e if e.name == "upright" else dataclasses.replace(e, inertia=dataclasses.replace(
            e.inertia, mass_kg=eps if e.inertia.mass_kg else 0.0, inertia_kgmm2=e.inertia.inertia_kgmm2 * eps,
            end_masses_kg=tuple(eps for _ in e.inertia.end_masses_kg))) for e in dw.entities))
    light = modes(dataclasses.replace(dw_static, model=tiny))
    assert light.n_modes == dw.n_unknowns - len(dw.spring_rods)  # only the rods' spin is massless
    np.testing.assert_allclose(light.frequencies_Hz[:6], ref.frequencies_Hz, rtol=1e-4)
    assert light.frequencies_Hz[6] > 20 * ref.frequencies_Hz[5]


def test_shapes_are_mass_normalised_and_diagonalise_the_stiffness(dw_static):
    mr = modes(dw_static)
    P = mr.shapes
    np.testing.assert_allclose(P.T @ mr.mass @ P, np.eye(mr.n_modes), atol=1e-9)
    w2 = (2 * np.pi * mr.frequencies_Hz) ** 2
    np.testing.assert_allclose(N_PER_MM_TO_KG_PER_S2 * P.T @ mr.stiffness @ P, np.diag(w2),
                               atol=1e-7 * w2.max())
    np.testing.assert_allclose(mr.kinetic.sum(axis=(1, 2)), 1.0, rtol=1e-12)
    np.testing.assert_allclose(mr.strain.sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(np.diff(mr.frequencies_Hz) >= 0) and mr.frequencies_Hz[0] > 0


def test_bundled_models_have_masses_and_plausible_first_modes():
    import glob
    from pathlib import Path
    for f in sorted(glob.glob(str(Path(__file__).resolve().parents[1] / "config" / "*.yaml"))):
        m = load_model(f)
        carrier = m.entities[m.entity_index(m.wheel.carrier)].inertia
        assert carrier is not None and 15 <= carrier.mass_kg <= 30, f
        from virtual_kc.solver.loads import wheel_load
        r = solve(m, LoadCase(loads=tuple(wheel_load(w, (0.0, 0.0, 4709.0)) for w in m.wheels)))
        mr = modes(r)
        # the first modes are the wheels' vertical motion on the springs (an axle: one per wheel,
        # in phase and in opposition), 4-12 Hz without a tyre on a passenger car; the racing
        # pushrod corner (148 N/mm wheel rate, 21 kg) sits near sqrt(148e3 / 21) / 2 pi = 13.4 Hz,
        # its axle's opposed mode (the bar adds about 80 N/mm) near 16.6 Hz
        top = 20.0 if "pushrod" in Path(f).name else 12.0
        for k in range(len(m.wheels)):
            assert "vertical (wheel hop)" in mr.descriptions[k], (f, k, mr.descriptions[k])
            assert 4.0 < mr.frequencies_Hz[k] < top, (f, mr.frequencies_Hz[k])


# -- errors ---------------------------------------------------------------------------------------
def test_a_model_without_masses_is_a_clear_error():
    m = model_from_text(re.sub(r"\n    inertia: .*", "", ONE_BODY), "nomass.yaml")
    with pytest.raises(ConfigError) as info:
        modes(solve(m, LoadCase.zero()))
    msg = str(info.value)
    assert msg.startswith("nomass.yaml: bodies.block.inertia: found a model without masses")
    assert "mass_kg" in msg and "\n" not in msg


@pytest.mark.parametrize("bad, field, fragment", [
    ("{mass_kg: -2, centre_of_mass: G}", "bodies.block.inertia.mass_kg", "the number -2"),
    ("{mass_kg: 2, centre_of_mass: Q}", "bodies.block.inertia.centre_of_mass", "unknown hardpoint 'Q'"),
    ("{mass_kg: 2, centre_of_mass: G, inertia_kgmm2: {xx: 1, yy: 1, zz: 5}}", "bodies.block.inertia.inertia_kgmm2",
     "above the sum of the other two"),
    ("{mass_kg: 2, centre_of_mass: G, inertia_kgmm2: {xx: 1, yy: 1, zz: 1, xy: 3}}",
     "bodies.block.inertia.inertia_kgmm2", "negative principal moment"),
    ("{mass_kg: 2, centre_of_mass: G, inertia: 1}", "bodies.block.inertia.inertia", "did you mean 'inertia_kgmm2'"),
    ("{mass_kg: 2}", "bodies.block.inertia.centre_of_mass", "the field is missing"),
])
def test_bad_inertia_blocks_are_one_line_errors_with_the_line(bad, field, fragment):
    text = re.sub(r"inertia: \{mass_kg: 20.*\}\}", "inertia: " + bad, ONE_BODY)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "inertia: " + bad in ln)
    with pytest.raises(ConfigError) as info:
        model_from_text(text, "bad.yaml")
    e = info.value
    assert (e.field, e.line) == (field, line) and fragment in str(e), str(e)


def test_spring_rod_end_masses_are_checked():
    text = load_model("double_wishbone.yaml").source_text.replace("end_masses_kg: [0.8, 0.8]",
                                                                   "end_masses_kg: [0.8]")
    with pytest.raises(ConfigError) as info:
        model_from_text(text, "dw.yaml")
    assert info.value.field == "spring_rods.spring.end_masses_kg" and "a list of 1 items" in str(info.value)


def test_a_result_that_did_not_converge_is_refused(dw):
    r = solve(dw, LoadCase(loads=(PointLoad("upright", "CP", (0.0, -1e6, 0.0)),)))
    assert not r.converged
    with pytest.raises(ValueError, match="converged equilibrium"):
        modes(r)
