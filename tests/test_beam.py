"""The beam element (``beams:``, virtual_kc/model/beams.py; docs/model_format.md "Beams").

On models written here (own names and hardpoints): a cantilever from the chassis against the
closed forms (Euler-Bernoulli and Timoshenko) and against the 12x12 beam stiffness, exact under a
large rigid motion; a beam far stiffer than the bushings against a rigid joint; a twist-beam axle
with hinged arms against the hand value of its roll stiffness from GJ, EI and the arms'
geometry; and the bundled config/twist_beam_axle.yaml (equilibrium, mirror symmetry, the roll
run's breakdown).
"""
import math
import textwrap

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.analysis.breakdown import design_breakdown, element_kinds
from virtual_kc.errors import ConfigError
from virtual_kc.model.equations import Action, evaluate, tangent_stiffness
from virtual_kc.model.loading import model_from_text
from virtual_kc.model.rotations import angles_from_matrix, matrix_from_angles

EX = np.array([0.6, 0.64, 0.48])  # the cantilever's axis, oblique to every vehicle axis
L_MM = 400.0
ROOT = np.array([100.0, 200.0, 300.0])
TIP = ROOT + L_MM * EX
SEC = dict(EA=4.0e8, EIy=8.0e11, EIz=5.0e11, GJ=3.0e11)


def cantilever_text(elements=1, shear="", section=None):
    s = section or (f"{{EA_N: {SEC['EA']}, EI_y_Nmm2: {SEC['EIy']}, EI_z_Nmm2: {SEC['EIz']}, "
                    f"GJ_Nmm2: {SEC['GJ']}{shear}}}")
    return textwrap.dedent(f"""
        name: cantilever
        units: {{length: mm, force: N, moment: N*mm, angle: deg}}
        side: left
        hardpoints:
          ROOT: {ROOT.tolist()}
          TIP: {TIP.tolist()}
          PATCH: {(TIP - [0, 0, 300]).tolist()}
        bodies:
          tip: {{points: [TIP, PATCH], reference: TIP}}
        beams:
          arm:
            connects: [chassis, tip]
            ends: [ROOT, TIP]
            y_axis: [0, 0, 1]
            section: {s}
            elements: {elements}
        wheel: {{carrier: tip, centre: TIP, contact_patch: PATCH}}
        """)


def beam_frame():
    ey = np.array([0.0, 0.0, 1.0]) - EX[2] * EX
    ey /= np.linalg.norm(ey)
    return np.column_stack([EX, ey, np.cross(EX, ey)])


def closed_form_flexibility(L, EA, EIy, EIz, GJ, GAy=math.inf, GAz=math.inf):
    """The cantilever's tip flexibility in the beam frame: [u; theta] = C [F; M] at the tip."""
    C = np.zeros((6, 6))
    C[0, 0] = L / EA
    C[1, 1] = L ** 3 / (3 * EIz) + L / GAy
    C[2, 2] = L ** 3 / (3 * EIy) + L / GAz
    C[1, 5] = C[5, 1] = L ** 2 / (2 * EIz)
    C[2, 4] = C[4, 2] = -L ** 2 / (2 * EIy)
    C[3, 3] = L / GJ
    C[4, 4] = L / EIy
    C[5, 5] = L / EIz
    return C


def beam_stiffness_12(L, EA, EIy, EIz, GJ):
    """The 12x12 Euler-Bernoulli stiffness in the beam frame, dofs [u v w tx ty tz] at node 1, node 2."""
    K = np.zeros((12, 12))
    def put(i, j, block):
        idx = np.array([i, j])
        K[np.ix_(idx, idx)] += block * np.array([[1, -1], [-1, 1]])
    put(0, 6, EA / L)
    put(3, 9, GJ / L)
    for v, t, EI, s in ((1, 5, EIz, 1.0), (2, 4, EIy, -1.0)):
        idx = [v, t, v + 6, t + 6]
        k = EI / L ** 3 * np.array([[12, 6 * L * s, -12, 6 * L * s], [6 * L * s, 4 * L * L, -6 * L * s, 2 * L * L],
                                    [-12, -6 * L * s, 12, -6 * L * s], [6 * L * s, 2 * L * L, -6 * L * s, 4 * L * L]])
        K[np.ix_(idx, idx)] += k
    return K


def blockdiag(B, n):
    T = np.zeros((3 * n, 3 * n))
    for i in range(n):
        T[3 * i:3 * i + 3, 3 * i:3 * i + 3] = B
    return T


# ------------------------------------------------------------------------------------------------
# The cantilever
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("elements", [1, 4])
def test_cantilever_tip_flexibility_is_the_closed_form(elements):
    """The tangent (exact, complex step) tip flexibility equals PL^3/3EI, PL^2/2EI, ML/EI, ML^2/2EI,
    PL/EA, TL/GJ in every direction to 1e-6 relative; one segment or a chain of four alike."""
    m = model_from_text(cantilever_text(elements))
    J = tangent_stiffness(m)
    i = m.layout.entity_index["tip"]
    C_model = -np.linalg.inv(J)[6 * i:6 * i + 6, 6 * i:6 * i + 6]  # residual = wrench: J dU + W = 0
    B = beam_frame()
    T = blockdiag(B, 2)
    C = T @ closed_form_flexibility(L_MM, SEC["EA"], SEC["EIy"], SEC["EIz"], SEC["GJ"]) @ T.T
    scale = np.abs(C).max(axis=1)
    np.testing.assert_allclose(C_model / np.sqrt(np.outer(scale, scale)), C / np.sqrt(np.outer(scale, scale)),
                               atol=1e-9)
    loc = T.T @ C_model @ T
    for (r, c), v in {(1, 1): L_MM ** 3 / (3 * SEC["EIz"]), (5, 1): L_MM ** 2 / (2 * SEC["EIz"]),
                      (4, 4): L_MM / SEC["EIy"], (2, 4): -L_MM ** 2 / (2 * SEC["EIy"]),
                      (0, 0): L_MM / SEC["EA"], (3, 3): L_MM / SEC["GJ"]}.items():
        assert loc[r, c] == pytest.approx(v, rel=1e-6)


def test_cantilever_solved_under_tip_force_and_moment():
    """Solved (Newton, the rig's solver) under a tip force and a tip moment along each beam axis:
    the tip's deflection and twist are the closed forms to 1e-6 relative (loads small enough
    that the geometric nonlinearity, of order theta^2, stays below it)."""
    m = model_from_text(cantilever_text())
    B = beam_frame()
    C = closed_form_flexibility(L_MM, SEC["EA"], SEC["EIy"], SEC["EIz"], SEC["GJ"])
    i = m.layout.entity_index["tip"]
    for k in range(6):
        w = np.zeros(6)
        w[k] = 1000.0 if k < 3 else 1.0e5  # N, N*mm
        F, M = B @ w[:3], B @ w[3:]
        r = solve(m, LoadCase.at_wheel(m, tuple(F), tuple(M), at="TIP"))
        assert r.converged, r.message
        u = np.asarray(r.x[6 * i:6 * i + 3])
        rot = matrix_from_angles(np.asarray(r.x[6 * i + 3:6 * i + 6])[None])[0]
        theta = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]]) / 2.0
        got = np.concatenate([B.T @ u, B.T @ theta])
        want = C @ w
        big = np.abs(want) > 1e-3 * np.abs(want).max()
        np.testing.assert_allclose(got[big], want[big], rtol=1e-6)
        assert np.all(np.abs(got[~big]) < 1e-4 * np.abs(want).max())


def test_timoshenko_adds_the_shear_compliance():
    """With shear areas (material + section geometry): v = PL^3/3EI + PL/(kappa G A); the rotations
    and the moment response are Euler-Bernoulli's."""
    E, G = 210000.0, 80770.0
    A, Iy, Iz, Jt, Asy, Asz = 900.0, 3.0e5, 2.0e5, 4.0e5, 750.0, 600.0
    sec = (f"{{A_mm2: {A}, I_y_mm4: {Iy}, I_z_mm4: {Iz}, J_mm4: {Jt}, shear_area_y_mm2: {Asy}, "
           f"shear_area_z_mm2: {Asz}}}\n            material: {{E_MPa: {E}, G_MPa: {G}}}")
    m = model_from_text(cantilever_text(section=sec))
    J = tangent_stiffness(m)
    T = blockdiag(beam_frame(), 2)
    loc = T.T @ (-np.linalg.inv(J)) @ T
    C = closed_form_flexibility(L_MM, E * A, E * Iy, E * Iz, G * Jt, G * Asy, G * Asz)
    np.testing.assert_allclose(loc, C, atol=1e-9 * np.abs(C).max())
    assert loc[1, 1] - L_MM ** 3 / (3 * E * Iz) == pytest.approx(L_MM / (G * Asy), rel=1e-6)
    assert loc[1, 1] > 1.01 * L_MM ** 3 / (3 * E * Iz)  # the shear term is not negligible here


def free_beam_text(elements=1):
    """Two bodies joined by the beam, the root one also held to the chassis by a bushing at its
    reference point (which the stiffness comparison removes)."""
    t = cantilever_text(elements).replace("connects: [chassis, tip]", "connects: [root, tip]")
    t = t.replace("bodies:\n", "bodies:\n  root: {points: [ROOT], reference: ROOT}\n")
    return t + textwrap.dedent("""
        bushings:
          hold_root: {connects: [chassis, root], at: ROOT, stiffness: {x: 1000, y: 1000, z: 1000, rx: 1.0e5, ry: 1.0e5, rz: 1.0e5}}
        """)


@pytest.mark.parametrize("elements", [1, 3])
def test_two_node_stiffness_is_the_12x12_beam_matrix(elements):
    """Between two free bodies the tangent stiffness is T K_EB T^T (K_BB is the cantilever's), to
    1e-9 of its largest term; a chain of three segments has the same end stiffness (condensed)."""
    m = model_from_text(free_beam_text(elements))
    J = -tangent_stiffness(m)
    hold = m.bushing("hold_root")
    ir, it = m.layout.entity_index["root"], m.layout.entity_index["tip"]
    # remove the hold (1000 N/mm, 1e5 N*mm/deg at the root's reference) from the root's block
    Kh = np.diag([1000.0] * 3 + [1.0e5 * 180.0 / math.pi] * 3)
    assert hold.at == "ROOT"
    J[6 * ir:6 * ir + 6, 6 * ir:6 * ir + 6] -= Kh
    ends = np.r_[np.arange(6 * ir, 6 * ir + 6), np.arange(6 * it, 6 * it + 6)]
    inner = np.setdiff1d(np.arange(J.shape[0]), ends)
    K = J[np.ix_(ends, ends)]
    if len(inner):
        K = K - J[np.ix_(ends, inner)] @ np.linalg.solve(J[np.ix_(inner, inner)], J[np.ix_(inner, ends)])
    T = blockdiag(beam_frame(), 4)
    want = T @ beam_stiffness_12(L_MM, SEC["EA"], SEC["EIy"], SEC["EIz"], SEC["GJ"]) @ T.T
    np.testing.assert_allclose(K, want, atol=1e-9 * np.abs(want).max())
    if elements == 1:
        Kc = -tangent_stiffness(model_from_text(cantilever_text()))
        np.testing.assert_allclose(Kc, want[6:, 6:], atol=1e-9 * np.abs(want).max())


def test_exact_under_large_rigid_motion():
    """Co-rotational exactness: a rigid motion of both ends (40 deg about an oblique axis plus a
    translation) leaves the beam unloaded, and a deformation on top of it gives the deformation's
    wrenches rotated with it, to rounding, however large the rotation."""
    m = model_from_text(free_beam_text())
    lay = m.layout
    ir, it = lay.entity_index["root"], lay.entity_index["tip"]
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    phi = math.radians(40.0)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    Q = np.eye(3) + math.sin(phi) * Kx + (1 - math.cos(phi)) * Kx @ Kx
    t = np.array([35.0, -20.0, 60.0])
    rng = np.random.default_rng(3)
    dU_tip = np.concatenate([rng.normal(size=3) * 0.05, rng.normal(size=3) * 1e-3])

    def state(Qm, tm, deform):
        U = np.zeros(m.n_unknowns)
        for i, dd in ((ir, np.zeros(6)), (it, deform)):
            r0 = lay.ref_mm[i]
            Rd = matrix_from_angles(dd[3:][None])[0]
            U[6 * i:6 * i + 3] = Qm @ (r0 + dd[:3]) + tm - r0
            U[6 * i + 3:6 * i + 6] = angles_from_matrix((Qm @ Rd)[None])[0]
        return U

    def beam_wrench(U):
        _, det = evaluate(m, U[None], Action(), details=True)
        j = [b.name for b in m.bushings].index("arm")
        return det["Fg"][0, j], det["Mg"][0, j], det["q"][0, j]

    F0, M0, q0 = beam_wrench(state(Q, t, np.zeros(6)))
    assert np.abs(q0).max() < 1e-9 and np.abs(F0).max() < 1e-4 and np.abs(M0).max() < 1e-2
    F1, M1, q1 = beam_wrench(state(np.eye(3), np.zeros(3), dU_tip))
    F2, M2, q2 = beam_wrench(state(Q, t, dU_tip))
    np.testing.assert_allclose(q2, q1, atol=1e-9 * np.abs(q1).max())
    np.testing.assert_allclose(F2, Q @ F1, atol=1e-8 * np.abs(F1).max())
    np.testing.assert_allclose(M2, Q @ M1, atol=1e-8 * np.abs(M1).max())
    assert np.abs(F1).max() > 1e3  # the deformation loads the beam


# ------------------------------------------------------------------------------------------------
# The rigid-link limit
# ------------------------------------------------------------------------------------------------
LINK = textwrap.dedent("""
    name: link_on_rubber
    units: {length: mm, force: N, moment: N*mm, angle: deg}
    side: left
    hardpoints:
      MOUNT_F: [150, 300, 250]
      MOUNT_R: [-150, 320, 250]
      KNEE: [0, 480, 230]
      HUB: [20, 700, 260]
      GROUNDPT: [20, 700, -40]
    bushing_types:
      rubber: {x: 800, y: 1500, z: 800, rx: 3.0e4, ry: 2.0e3, rz: 3.0e4}
    bodies:
      inner: {points: [MOUNT_F, MOUNT_R, KNEE]}
      outer: {points: [KNEE, HUB, GROUNDPT]}
    bushings:
      front: {connects: [chassis, inner], at: MOUNT_F, stiffness: rubber}
      rear: {connects: [chassis, inner], at: MOUNT_R, stiffness: rubber}
    __JOINT__
    wheel: {carrier: outer, centre: HUB, contact_patch: GROUNDPT}
    """)


def test_a_beam_far_stiffer_than_the_bushings_is_a_rigid_link():
    """Two bodies joined by a steel-like beam scaled 10^4 stiffer, on rubber mounts: the wheel's
    compliance equals the same model's with the two bodies made one rigid body, to 1e-3; at the
    real steel section the beam adds compliance of its own (the comparison can fail)."""
    beam = ("beams:\n  knee_beam:\n    connects: [inner, outer]\n    ends: [KNEE, HUB]\n    y_axis: [1, 0, 0]\n"
            "    section: {{EA_N: {a}, EI_y_Nmm2: {b}, EI_z_Nmm2: {b}, GJ_Nmm2: {c}}}\n")
    joint_text = LINK.replace("__JOINT__\n", "").replace(  # the two bodies made one: truly rigid
        "  inner: {points: [MOUNT_F, MOUNT_R, KNEE]}\n  outer: {points: [KNEE, HUB, GROUNDPT]}\n",
        "  inner: {points: [MOUNT_F, MOUNT_R, KNEE, HUB, GROUNDPT]}\n").replace("carrier: outer", "carrier: inner")
    ref = model_from_text(joint_text)
    load = (300.0, 1500.0, 800.0)

    def response(m):
        r = solve(m, LoadCase.at_wheel(m, load))
        assert r.converged, r.message
        return np.array([r.channels[k] for k in ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dToe_deg")])

    want = response(ref)
    steel = (2.0e8, 3.0e10, 2.5e10)  # a 40 x 4 mm steel tube's EA, EI, GJ (N, N*mm^2)
    for scale, close in ((1.0e4, True), (1.0, False)):
        text = LINK.replace("__JOINT__\n", beam.format(a=steel[0] * scale, b=steel[1] * scale,
                                                            c=steel[2] * scale))
        got = response(model_from_text(text))
        err = np.abs(got - want).max() / np.abs(want).max()
        assert (err < 1e-3) == close, (scale, err)


# ------------------------------------------------------------------------------------------------
# A twist-beam axle written here: hinged arms, so the roll stiffness has a closed form
# ------------------------------------------------------------------------------------------------
TB = dict(GJ=1.8e9, EIy=3.0e10, EIz=6.0e10, a=60.0, h=30.0, l=460.0, ls=430.0, half=545.0, track=1500.0,
          k_spring=30.0)


def hinged_twist_beam_text(hinge="{x: 1.0e6, y: 1.0e6, z: 1.0e6, rx: 1.0e9, ry: 0, rz: 1.0e9}", elements=2):
    p = TB
    y_w = p["track"] / 2
    return textwrap.dedent(f"""
        name: hinged_twist_beam
        units: {{length: mm, force: N, moment: N*mm, angle: deg}}
        hardpoints:
          HINGE_L: [0, 640, 310]
          HINGE_R: [0, -640, 310]
          SHEAR_L: [{-p['a']}, {p['half']}, {310 + p['h']}]
          SHEAR_R: [{-p['a']}, {-p['half']}, {310 + p['h']}]
          HUB_L: [{-p['l']}, {y_w}, 300]
          HUB_R: [{-p['l']}, {-y_w}, 300]
          PATCH_L: [{-p['l']}, {y_w}, 0]
          PATCH_R: [{-p['l']}, {-y_w}, 0]
          SEAT_L: [{-p['ls']}, 600, 330]
          SEAT_R: [{-p['ls']}, -600, 330]
          TOWER_L: [{-p['ls']}, 600, 600]
          TOWER_R: [{-p['ls']}, -600, 600]
        bodies:
          arm_L: {{points: [HINGE_L, SHEAR_L, HUB_L, PATCH_L, SEAT_L], reference: HINGE_L}}
          arm_R: {{points: [HINGE_R, SHEAR_R, HUB_R, PATCH_R, SEAT_R], reference: HINGE_R}}
        spring_rods:
          coil_L: {{ends: [SEAT_L, TOWER_L], axial: {p['k_spring']}, preload: {{force_N: 2500}}, role: spring}}
          coil_R: {{ends: [SEAT_R, TOWER_R], axial: {p['k_spring']}, preload: {{force_N: 2500}}, role: spring}}
        bushings:
          hinge_L: {{connects: [chassis, arm_L], at: HINGE_L, stiffness: {hinge}}}
          hinge_R: {{connects: [chassis, arm_R], at: HINGE_R, stiffness: {hinge}}}
          seat_L: {{connects: [arm_L, coil_L], at: SEAT_L, stiffness: {{x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 0}}}}
          seat_R: {{connects: [arm_R, coil_R], at: SEAT_R, stiffness: {{x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 0}}}}
          tower_L: {{connects: [chassis, coil_L], at: TOWER_L, stiffness: {{x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 100}}}}
          tower_R: {{connects: [chassis, coil_R], at: TOWER_R, stiffness: {{x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 100}}}}
        beams:
          cross_beam:
            connects: [arm_L, arm_R]
            ends: [SHEAR_L, SHEAR_R]
            y_axis: [1, 0, 0]
            section: {{EA_N: 3.0e8, EI_y_Nmm2: {p['EIy']}, EI_z_Nmm2: {p['EIz']}, GJ_Nmm2: {p['GJ']}}}
            elements: {elements}
        wheels:
          rear_left: {{carrier: arm_L, centre: HUB_L, contact_patch: PATCH_L, side: left}}
          rear_right: {{carrier: arm_R, centre: HUB_R, contact_patch: PATCH_R, side: right}}
        """)


def hand_roll_stiffness_Nm_per_deg():
    """Hinged arms (about Y through the pivots): a roll phi turns them by -+(t/2) phi / l, so the
    beam twists by t phi / l and its shear-centre ends, a behind and h above the hinge axis,
    move apart by a and h times that (S-bending, the ends held against turning):
    K_beam = (t/l)^2 (GJ/L + 12 EI_y a^2/L^3 + 12 EI_z h^2/L^3); the vertical springs ls behind
    the hinge: K_springs = 2 k (ls/l)^2 (t/2)^2. N*mm/rad -> N*m/deg."""
    p = TB
    L = 2 * p["half"]
    beam = (p["track"] / p["l"]) ** 2 * (p["GJ"] / L + 12 * p["EIy"] * p["a"] ** 2 / L ** 3
                                         + 12 * p["EIz"] * p["h"] ** 2 / L ** 3)
    springs = 2 * p["k_spring"] * (p["ls"] / p["l"]) ** 2 * (p["track"] / 2) ** 2
    to = math.pi / 180 / 1000
    return beam * to, springs * to


def test_twist_beam_roll_stiffness_is_the_hand_value():
    """Hinged arms: the beam's share of the roll stiffness and the total equal the hand values
    (without the spring preload: the hand value has no preload geometry term) within 2 %."""
    m = model_from_text(hinged_twist_beam_text())
    beam_hand, springs_hand = hand_roll_stiffness_Nm_per_deg()
    b = design_breakdown(m, "roll", preload_factor=0.0)
    assert {n: e["kind"] for n, e in b["elements"].items() if n.startswith("cross_beam")} == {
        "cross_beam_seg1": "beam", "cross_beam_seg2": "beam"}
    assert b["groups"]["beams"] == pytest.approx(beam_hand, rel=0.02)
    assert b["groups"]["springs"] == pytest.approx(springs_hand, rel=0.02)
    assert b["total"] == pytest.approx(beam_hand + springs_hand, rel=0.02)
    assert math.fsum(e["value"] for e in b["elements"].values()) + b["preload_geometry"] == pytest.approx(
        b["total"], rel=1e-9)
    # the twist term alone is not the answer: the S-bending of the offset shear centre counts
    L = 2 * TB["half"]
    twist_only = (TB["track"] / TB["l"]) ** 2 * TB["GJ"] / L * math.pi / 180 / 1000
    assert b["groups"]["beams"] > 1.05 * twist_only
    # in bounce both hinged arms turn alike about one axis: the beam does not deform
    bb = design_breakdown(m, "bounce", preload_factor=0.0)
    assert abs(bb["groups"]["beams"]) < 1e-6 * bb["total"]


def test_twist_beam_roll_fit_matches_the_breakdown_and_is_symmetric():
    """The roll sequence's fitted roll stiffness (finite travel, the solver) agrees with the
    tangent breakdown (spring preloads applied) to 1 %; the wheels respond as mirror images;
    global equilibrium holds under a load on one wheel."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    m = model_from_text(hinged_twist_beam_text())
    seq = load_sequence("roll")
    steps = list(iter_steps(m, seq))
    assert all(s.converged for s in steps), [s.message for s in steps if not s.converged][:1]
    summary = summary_from_rows([row_of(s) for s in steps], run_meta(m, seq))
    fit = summary["gradients"]["roll_stiffness_Nm_per_deg"]["value"]
    tangent = summary["model"]["breakdown_design"]["roll_stiffness"]
    assert fit == pytest.approx(tangent["total"], rel=0.01)
    assert tangent["groups"]["beams"] / tangent["total"] > 0.5
    n = 21  # roll.yaml: -50 to 50 mm in 21 steps, then back
    for i in (2, 5, 8):  # the left wheel at +roll is the right one's mirror image at -roll
        a_ch, b_ch = steps[i].channels, steps[n - 1 - i].channels
        assert steps[i].inputs["left.wheel_travel_mm"] == -steps[n - 1 - i].inputs["left.wheel_travel_mm"]
        for k, sgn in (("dX_mm", 1), ("dY_mm", -1), ("dZ_mm", 1), ("dCamber_deg", 1), ("dToe_deg", 1)):
            a, b = a_ch[f"rear_left.{k}"], b_ch[f"rear_right.{k}"]
            assert a == pytest.approx(sgn * b, abs=1e-7 + 1e-6 * abs(a)), k
    r = solve(m, LoadCase.at_wheel(m, (-800, 1200, 2500), wheel="rear_left"))
    assert r.converged and r.equilibrium_error() < 1e-6
    np.testing.assert_allclose(r.chassis_load[:3], [-800, 1200, 2500], atol=1e-3)


# ------------------------------------------------------------------------------------------------
# Input errors: file, field, what is wrong
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, field, found", [
    ("connects: [chassis, tip]", "connects: [chassis, tap]", "beams.arm.connects[1]", "unknown element 'tap'"),
    ("connects: [chassis, tip]", "connects: [tip, tip]", "beams.arm.connects", "'tip' on both sides"),
    ("ends: [ROOT, TIP]", "ends: [ROOT, ROOT]", "beams.arm.ends", "length 0"),
    ("y_axis: [0, 0, 1]", "y_axis: [0.6, 0.64, 0.48]", "beams.arm.y_axis", "along the beam axis"),
    ("elements: 1", "elements: 0", "beams.arm.elements", "number 0"),
    ("GJ_Nmm2: 3", "GJ_Nmm2: -3", "beams.arm.section.GJ_Nmm2", "number -3"),
    ("GJ_Nmm2: 3", "GJ_mm4: 3", "beams.arm.section.GJ_mm4", "unknown field"),
    ("y_axis: [0, 0, 1]", "y_axis: NOWHERE", "beams.arm.y_axis", "unknown hardpoint 'NOWHERE'"),
    ("elements: 1", "elements: 1\n    material: {E_MPa: 210000, G_MPa: 80770}", "beams.arm.section.EA_N",
     "EA_N together with material"),
    ("connects: [chassis, tip]", "connects: [rack, tip]", "beams.arm.connects[0]", "the rack"),
    ("EI_y_Nmm2: 800000000000.0", "EI_y_Nmm2: 8.0e16", "beams.arm.section", "segment rate of"),
])
def test_bad_beam_input_names_file_field_and_problem(old, new, field, found):
    text = cantilever_text()
    assert old in text
    with pytest.raises(ConfigError) as e:
        model_from_text(text.replace(old, new), "my_beam.yaml")
    msg = str(e.value)
    assert "my_beam.yaml" in msg and field in msg and found in msg, msg


def test_a_beam_on_a_spring_rod_is_refused():
    text = hinged_twist_beam_text().replace("connects: [arm_L, arm_R]", "connects: [arm_L, coil_R]")
    with pytest.raises(ConfigError, match=r"beams\.cross_beam\.connects\[1\].*a rigid body or chassis"):
        model_from_text(text, "tb.yaml")


# ------------------------------------------------------------------------------------------------
# The bundled twist-beam axle
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bundled():
    return load_model("twist_beam_axle.yaml")


def test_bundled_twist_beam_is_a_beam_axle(bundled):
    m = bundled
    assert m.is_axle and m.left_right_wheels is not None and len(m.beams) == 1
    kinds = element_kinds(m)
    assert [n for n, k in kinds.items() if k == "beam"] == list(m.beams[0].segments)
    b = design_breakdown(m, "roll")
    assert b["groups"]["beams"] > 0.3 * b["total"]  # the beam is the axle's anti-roll element
    assert math.fsum(e["value"] for e in b["elements"].values()) + b["preload_geometry"] == pytest.approx(
        b["total"], rel=1e-9)


def test_bundled_twist_beam_mirror_symmetry_and_equilibrium(bundled):
    m = bundled
    left = LoadCase.at_wheel(m, (-600, 1500, 1200), wheel="rear_left")
    right = LoadCase.at_wheel(m, (-600, -1500, 1200), wheel="rear_right")
    rl, rr = solve(m, left), solve(m, right)
    assert rl.converged and rr.converged
    assert rl.equilibrium_error() < 1e-6
    np.testing.assert_allclose(rl.chassis_load[:3], [-600, 1500, 1200], atol=1e-3)
    for k, sgn in (("dX_mm", 1), ("dY_mm", -1), ("dZ_mm", 1), ("dCamber_deg", 1), ("dToe_deg", 1)):
        a, b = rl.channels[f"rear_left.{k}"], rr.channels[f"rear_right.{k}"]
        assert a == pytest.approx(sgn * b, abs=1e-7 + 1e-7 * abs(a)), k
        c, d = rl.channels[f"rear_right.{k}"], rr.channels[f"rear_left.{k}"]
        assert c == pytest.approx(sgn * d, abs=1e-7 + 1e-7 * abs(c)), k


def spherical_pivot_hand_roll(m, spring_rate_N_per_mm):
    """Hand value of a twist-beam axle's roll stiffness with its arms on spherical pivots (rigid
    arms turning about their pivot points, ``PIVOT_L``/``PIVOT_R``): in roll the right arm turns by
    (wx, -wy, wz) when the left one turns by w; the beam, one elastic-centre spring at mid-track
    with (EA/L, 12EI_z/L^3, 12EI_y/L^3, GJ/L, EI_y/L, EI_z/L) in its own frame, deforms by the
    difference of the two arms' motions there; each spring compresses by w . ((seat - pivot) x e).
    The energy 1/2 w^T A w is least, with the left patch down by t/2 per rad, at w ~ A^-1 c
    (c: the patch's vertical travel per w): K = (t/2)^2 / (c^T A^-1 c). Returns (total, beam's
    share) in N*m/deg."""
    hp = m.hardpoints
    P_L, P_R = hp["PIVOT_L"], hp["PIVOT_R"]
    mid = 0.5 * (hp["BEAM_L"] + hp["BEAM_R"])
    bm = m.beams[0]
    L = bm.length_mm

    def skew(r):  # w x r = -skew(r) w
        return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])

    ex = (hp["BEAM_R"] - hp["BEAM_L"]) / L
    ey = np.array([1.0, 0.0, 0.0])  # the file's y_axis
    B = np.column_stack([ex, ey, np.cross(ex, ey)])
    k = [bm.EA_N / L, 12 * bm.EI_z_Nmm2 / L ** 3, 12 * bm.EI_y_Nmm2 / L ** 3, bm.GJ_Nmm2 / L,
         bm.EI_y_Nmm2 / L, bm.EI_z_Nmm2 / L]
    Kc = np.zeros((6, 6))
    Kc[:3, :3] = B @ np.diag(k[:3]) @ B.T
    Kc[3:, 3:] = B @ np.diag(k[3:]) @ B.T
    anti = np.diag([1.0, -1.0, 1.0])
    D = np.vstack([-skew(mid - P_R) @ anti + skew(mid - P_L), anti - np.eye(3)])
    e = hp["TOP_L"] - hp["SEAT_L"]
    e = e / np.linalg.norm(e)
    s = np.cross(hp["SEAT_L"] - P_L, e)
    A = D.T @ Kc @ D + 2 * spring_rate_N_per_mm * np.outer(s, s)
    c = np.cross(hp["CP_L"] - P_L, [0.0, 0.0, 1.0])
    t = hp["CP_L"][1] - hp["CP_R"][1]
    w = np.linalg.solve(A, c)
    w *= (t / 2) / (c @ w)
    to = math.pi / 180 / 1000  # N*mm/rad -> N*m/deg
    return float(w @ A @ w) * to, float(w @ D.T @ Kc @ D @ w) * to


def test_bundled_twist_beam_roll_stiffness_is_the_hand_value(bundled):
    """With the rubber taken out of the pivots (translations 1000x, rotations free: spherical
    pivots), the bundled axle's roll stiffness and the beam's share equal the hand value from the
    beam's GJ and EI and the arms' geometry within 2 % (measured: 0.9 % and 0.002 %); as it is,
    the beam carries less than the pure-torsion estimate (t/l)^2 GJ/L (the pivots' rubber lets the
    arms turn off the pivot axis), and the bushings add their share."""
    m = bundled
    hand_total, hand_beam = spherical_pivot_hand_roll(m, 32.0)
    spherical = m.with_translational_scale(1000.0).with_bushing_scale(0.0, "chassis", "all",
                                                                      directions=("rx", "ry", "rz"))
    b = design_breakdown(spherical, "roll", preload_factor=0.0)
    assert b["total"] == pytest.approx(hand_total, rel=0.02)
    assert b["groups"]["beams"] == pytest.approx(hand_beam, rel=0.02)
    bm = m.beams[0]
    hp = m.hardpoints
    t, l = hp["CP_L"][1] - hp["CP_R"][1], hp["PIVOT_L"][0] - hp["CP_L"][0]
    torsion_only = (t / l) ** 2 * bm.GJ_Nmm2 / bm.length_mm * math.pi / 180 / 1000
    real = design_breakdown(m, "roll")
    assert 0.7 * torsion_only < real["groups"]["beams"] < torsion_only
    assert real["groups"]["bushings (chassis)"] > 0.0


def test_roll_run_reports_roll_stiffness_and_the_beams_share(tmp_path):
    """`virtual-kc run --sequence roll --model twist_beam_axle.yaml`: summary.json and the report
    give the roll stiffness and the beam's share in the breakdown, which sums to the total."""
    import json
    from virtual_kc.cli import main
    out = tmp_path / "roll"
    assert main(["run", "--sequence", "roll", "--model", "twist_beam_axle.yaml", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    k = s["gradients"]["roll_stiffness_Nm_per_deg"]["value"]
    bd = s["model"]["breakdown_design"]["roll_stiffness"]
    assert bd["total"] == pytest.approx(k, rel=0.01)  # tangent at design vs the +-20 mm fit
    beams = bd["groups"]["beams"]
    assert beams == pytest.approx(sum(e["value"] for e in bd["elements"].values() if e["kind"] == "beam"), rel=1e-12)
    assert 0.3 * k < beams < 0.5 * k
    assert bd["parasitic"] == pytest.approx(bd["total"] - bd["groups"]["springs"] - beams, rel=1e-9)
    assert s["model"]["beams"] == [{"name": "twist_beam", "connects": ["arm_L", "arm_R"], "length_mm": 1120.0,
                                    "segments": ["twist_beam_seg1", "twist_beam_seg2"]}]
    report = (out / "report.html").read_text()
    assert "roll_stiffness_Nm_per_deg" in report and f"beams {beams:.4g}" in report
    assert "beam twist_beam (arm_L - arm_R, 1120 mm)" in report


def test_roll_steer_sign_follows_the_shear_centre_height():
    """The arm's roll axis runs from its pivot towards the beam's shear centre: with the shear
    centre 20 mm above the pivot axis the axle has roll understeer, 20 mm below the same
    oversteer (the camber, from the longitudinal offset, nearly unchanged)."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.resources import resolve_resource
    text = open(resolve_resource("twist_beam_axle.yaml", "config")).read()
    seq = load_sequence("roll")
    out = {}
    for z in (350, 310):  # the file's 20 mm above the pivots (Z 330), and 20 mm below
        t = text.replace("BEAM_L:   [-2350, 560, 350]", f"BEAM_L:   [-2350, 560, {z}]").replace(
            "BEAM_R:   [-2350, -560, 350]", f"BEAM_R:   [-2350, -560, {z}]")
        m = model_from_text(t, "tb.yaml")
        g = summary_from_rows([row_of(s) for s in iter_steps(m, seq)], run_meta(m, seq))["gradients"]
        out[z] = (g["axle_roll_steer_deg_per_deg"]["value"], g["axle_roll_camber_body_deg_per_deg"]["value"])
    (s_up, c_up), (s_dn, c_dn) = out[350], out[310]
    assert s_up > 0.01 and s_dn < -0.01
    assert s_up == pytest.approx(-s_dn, rel=0.1)
    assert c_up == pytest.approx(c_dn, rel=0.05) and c_up < 0


def test_a_corner_with_a_beam_mirrors_into_an_axle():
    """A single-corner file with a beam, taken as both corners of an axle (the right one
    mirrored): the beam is renamed with the corner's suffix, its frame mirrored, and the two
    wheels respond to mirrored loads as mirror images; the corner alone gives the axle's left
    wheel's response."""
    corner = LINK.replace("__JOINT__\n", "beams:\n  knee_beam:\n    connects: [inner, outer]\n"
                          "    ends: [KNEE, HUB]\n    y_axis: [1, 0, 0]\n"
                          "    section: {EA_N: 2.0e8, EI_y_Nmm2: 3.0e10, EI_z_Nmm2: 2.0e10, GJ_Nmm2: 2.5e10}\n"
                          "    elements: 3\n")
    axle = textwrap.dedent("""
        name: beam_corners
        units: {length: mm, force: N, moment: N*mm, angle: deg}
        corners:
          left_wheel: {file: corner.yaml, suffix: _L}
          right_wheel: {file: corner.yaml, mirror: true, suffix: _R}
        """)
    m = model_from_text(axle, "axle.yaml", corner_texts={"corner.yaml": corner})
    assert [b.name for b in m.beams] == ["knee_beam_L", "knee_beam_R"]
    assert m.beams[1].segments == ("knee_beam_seg1_R", "knee_beam_seg2_R", "knee_beam_seg3_R")
    assert m.beams[1].side_a == "inner_R" and m.beams[1].nodes == ("knee_beam_node1_R", "knee_beam_node2_R")
    single = model_from_text(corner, "corner.yaml")
    f = (300.0, 1500.0, 800.0)
    a = solve(m, LoadCase.at_wheel(m, f, wheel="left_wheel"))
    b = solve(m, LoadCase.at_wheel(m, (f[0], -f[1], f[2]), wheel="right_wheel"))
    c = solve(single, LoadCase.at_wheel(single, f))
    assert a.converged and b.converged and c.converged
    for k, sgn in (("dX_mm", 1), ("dY_mm", -1), ("dZ_mm", 1), ("dCamber_deg", 1), ("dToe_deg", 1)):
        la, rb = a.channels[f"left_wheel.{k}"], b.channels[f"right_wheel.{k}"]
        assert la == pytest.approx(sgn * rb, abs=1e-9 + 1e-7 * abs(la)), k
        assert la == pytest.approx(c.channels[k], abs=1e-9 + 1e-7 * abs(la)), k
    assert abs(a.channels["left_wheel.dToe_deg"]) > 1e-3  # not trivially zero


def test_an_axle_files_own_beam_joins_its_corners():
    """A beam in an axle file (after its corners), here a steel tube between the paper axle's
    lower-arm ball joints: it belongs to no wheel, adds its share to the roll stiffness, and the
    breakdown names it and still sums to the total."""
    from virtual_kc.resources import resolve_resource
    text = open(resolve_resource("double_wishbone_axle.yaml", "config")).read()
    base = model_from_text(text, str(resolve_resource("double_wishbone_axle.yaml", "config")))
    beam = textwrap.dedent("""
        beams:
          cross_tube:
            connects: [lower_arm_L, lower_arm_R]
            ends: [LAW_L, LAW_R]
            y_axis: [1, 0, 0]
            material: {E_MPa: 210000, G_MPa: 80770}
            section: {A_mm2: 300, I_y_mm4: 2.0e4, I_z_mm4: 2.0e4, J_mm4: 4.0e4}
        """)
    m = model_from_text(text + beam, str(resolve_resource("double_wishbone_axle.yaml", "config")))
    assert [b.name for b in m.beams] == ["cross_tube"] and m.element_wheel["cross_tube"] == ""
    r0, r1 = design_breakdown(base, "roll"), design_breakdown(m, "roll")
    assert r1["groups"]["beams"] > 0.05 * r1["total"]
    assert r1["total"] > r0["total"] + 0.5 * r1["groups"]["beams"]
    assert math.fsum(e["value"] for e in r1["elements"].values()) + r1["preload_geometry"] == pytest.approx(
        r1["total"], rel=1e-9)


def test_moving_a_beams_end_rebuilds_it_as_loading_does():
    """A design study's hardpoint move (``with_parts``) of the bundled twist beam's ends gives the
    model the file with the moved points loads: the same stiffness matrix (so the same roll
    steer and roll stiffness); a move that lays the section's y axis on the beam is refused."""
    from virtual_kc.resources import resolve_resource
    text = open(resolve_resource("twist_beam_axle.yaml", "config")).read()
    m = load_model("twist_beam_axle.yaml")
    moved = m.with_parts(hardpoints={"BEAM_L": [-2330, 560, 310], "BEAM_R": [-2330, -560, 310]})
    fresh = model_from_text(text.replace("BEAM_L:   [-2350, 560, 350]", "BEAM_L:   [-2330, 560, 310]").replace(
        "BEAM_R:   [-2350, -560, 350]", "BEAM_R:   [-2330, -560, 310]"), "tb.yaml")
    J1, J2, J0 = tangent_stiffness(moved), tangent_stiffness(fresh), tangent_stiffness(m)
    np.testing.assert_allclose(J1, J2, atol=1e-9 * np.abs(J2).max())
    assert np.abs(J1 - J0).max() > 1e-3 * np.abs(J0).max()  # the move matters
    assert moved.beams[0].length_mm == pytest.approx(1120.0)
    np.testing.assert_allclose(moved.hardpoints["twist_beam_node1"], [-2330, 0, 310])
    with pytest.raises(ValueError, match="twist_beam.*y axis"):
        m.with_parts(hardpoints={"BEAM_L": [-2350 + 1120, 0, 350], "BEAM_R": [-2350, 0, 350]})
    with pytest.raises(ValueError, match="'twist_beam_node1' is made by the beam 'twist_beam'"):
        m.with_parts(hardpoints={"twist_beam_node1": [-2350, 0, 360]})
