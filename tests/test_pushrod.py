"""Rockers and pushrods (issue 13, part 3): config/pushrod_double_wishbone.yaml and its motion ratio.

The central check: at small travel, the spring's motion ratio from the solver
(virtual_kc.analysis.motion_ratio) equals the lever geometry computed by hand from the hardpoints, with
no solver involved: the wishbones turn about their chassis axes, the upright follows from its two
ball joints and the trackrod (a 4x4 linear velocity problem), the pushrod passes the component of
its wishbone end's velocity along itself to the rocker, and the rocker multiplies it by the ratio
of its two lever arms about the pivot axis (the moment arms of the pushrod's and the spring's
lines of action). Motion ratio = pushrod-to-wheel ratio x rocker lever ratio.
"""
import math

import numpy as np
import pytest
import yaml

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.analysis.motion_ratio import motion_ratio, motion_ratio_from_rows, spring_rod_name
from virtual_kc.kc.runner import iter_steps
from virtual_kc.model.loading import model_from_text
from virtual_kc.resources import resolve_resource

MODEL = "pushrod_double_wishbone.yaml"


def _unit(v):
    return v / np.linalg.norm(v)


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _axis_from_angles_deg(ang):
    """The local x axis of X1Z2Y3 angles [rx, ry, rz] written out for ry only (the files' case):
    a rotation by ry about Y takes x to [cos ry, 0, -sin ry]."""
    rx, ry, rz = ang
    assert rx == 0 and rz == 0, "the hand formula below is written for a pivot axis tilted about Y only"
    c = math.radians(ry)
    return np.array([math.cos(c), 0.0, -math.sin(c)])


def hand_motion_ratio(P, rod_arm, rod_wheel_end, rod_rocker_end, pivot, pivot_axis, spring_rocker_end,
                      spring_chassis_end):
    """Spring compression per mm of wheel-centre bump from the design hardpoints ``P`` (mm).

    Returns (motion ratio, pushrod-to-wheel ratio, rocker lever ratio). ``rod_arm`` is "lower" or
    "upper": the wishbone that carries the push/pullrod's wheel end. Rigid links, instantaneous
    (design) geometry.
    """
    aL = _unit(P["LARc"] - P["LAFc"])  # lower wishbone's hinge axis through its two chassis joints
    aU = _unit(P["UARc"] - P["UAFc"])
    # Unknowns: upright angular velocity w (3) and the upper wishbone's rate s, for a unit rate of
    # the lower wishbone. Constraints: the upright's upper ball joint moves with the upper wishbone
    # (3) and the trackrod keeps its length (1); the rack is still.
    v_lbj = np.cross(aL, P["LAW"] - P["LAFc"])
    r_ul = P["UAW"] - P["LAW"]
    t = P["TRw"] - P["TRc"]
    A = np.zeros((4, 4))
    b = np.zeros(4)
    A[:3, :3] = -_skew(r_ul)  # w x r = -[r]x w
    A[:3, 3] = -np.cross(aU, P["UAW"] - P["UAFc"])
    b[:3] = -v_lbj
    A[3, :3] = np.cross(P["TRw"] - P["LAW"], t)  # (w x r) . t = w . (r x t)
    b[3] = -v_lbj @ t
    sol = np.linalg.solve(A, b)
    w, s = sol[:3], sol[3]
    v_wc = v_lbj + np.cross(w, P["WC"] - P["LAW"])
    if rod_arm == "lower":
        v_end = np.cross(aL, P[rod_wheel_end] - P["LAFc"])
    else:
        v_end = s * np.cross(aU, P[rod_wheel_end] - P["UAFc"])
    e_rod = _unit(P[rod_rocker_end] - P[rod_wheel_end])
    rod_ratio = (v_end @ e_rod) / v_wc[2]  # rod-end travel along the rod per mm of wheel travel
    n = pivot_axis
    r_rod = P[rod_rocker_end] - P[pivot]
    r_spring = P[spring_rocker_end] - P[pivot]
    e_spring = _unit(P[spring_rocker_end] - P[spring_chassis_end])  # spring lengthens along it
    # rocker turning at rate q about n: v = q n x r. The rod end's velocity along the rod equals the
    # rod's wheel end's; the spring compresses at -(v . e_spring).
    lever = -(np.cross(n, r_spring) @ e_spring) / (np.cross(n, r_rod) @ e_rod)
    return rod_ratio * lever, rod_ratio, lever


def _pushrod_hand(model):
    P = {k: np.asarray(v, float) for k, v in model.hardpoints.items()}
    axis = _axis_from_angles_deg(model.bushing("rocker_pivot").orientation_deg)
    return hand_motion_ratio(P, "lower", "PRw", "PRr", "RP", axis, "RS", "Sc")


def _stiffened(model, factor):
    """Every bushing's translational rates and the links' axial rates times ``factor``; the spring
    and the bushings' rotational rates as they are."""
    m = model.with_translational_scale(factor)
    for rod in m.spring_rods:
        if rod.role != "spring":
            m = m.with_rod_axial_scale(factor, rod.name)
    return m


@pytest.fixture(scope="module")
def model():
    return load_model(MODEL)


@pytest.fixture(scope="module")
def stiff(model):
    return _stiffened(model, 1e4)


def test_design_position_carries_the_sequences_wheel_load(model):
    """The preload is set so that the design position carries 4709 N (the file says so)."""
    r = solve(model, LoadCase(wheel_travel_mm=0.0))
    assert r.converged
    assert abs(r.channels["pad_force_N"] - 4709.0) < 1.0
    # the pushrod pushes (compression) and the spring is compressed at the design position
    assert r.channels["pushrod.force_N"] > 0 and r.channels["spring.force_N"] > 0


def test_motion_ratio_equals_the_lever_geometry_on_the_stiffened_model(stiff):
    """Rigid links (x1e4 translational and axial rates): solver = hand formula within 1e-4.

    Why 1e-4: the series compliance left after x1e4 is 1e-4 of the bundled model's 3.9 % gap (about
    4e-6, see the next test); the pivot's unscaled 1e7 N*mm/deg rates across its axis let the rocker
    tilt by about 2e-5 of the ratio; the central difference over +-0.5 mm is exact to the order
    0.5^2 * MR'' (MR' itself is 8e-4 /mm, so MR'' h^2 is far below 1e-6). Measured: 2.2e-5.
    """
    mr = motion_ratio(stiff, "spring", travel_mm=0.5)
    assert mr.converged
    hand, rod_ratio, lever = _pushrod_hand(stiff)
    assert 0.5 < rod_ratio < 0.7 and 1.2 < lever < 1.3  # the file's comments: ~0.6 and ~1.25
    assert mr.motion_ratio == pytest.approx(hand, rel=1e-4)


def test_bundled_motion_ratio_is_lower_by_its_series_compliance(model):
    """With the bundled (compliant) rod ends and pushrod the spring moves less than the linkage
    says: the compliances act in series with the spring. The loss is a few per cent and falls as
    1/stiffness (x10 stiffer: a tenth of the loss)."""
    hand = _pushrod_hand(model)[0]
    gap1 = 1.0 - motion_ratio(model).motion_ratio / hand
    gap10 = 1.0 - motion_ratio(_stiffened(model, 10.0)).motion_ratio / hand
    assert 0.02 < gap1 < 0.06, gap1  # measured 3.9 %
    assert gap10 / gap1 == pytest.approx(0.1, rel=0.1), (gap1, gap10)


def test_wheel_rate_is_the_spring_through_the_motion_ratio(stiff):
    """Virtual work on the rigid linkage: pad force P = F_s * MR(z), so the wheel rate is
    k * MR^2 + F_s * dMR/dz; the joints' rotational rates (rod-end friction, the rocker's bearings)
    add under 1 %."""
    mr = motion_ratio(stiff, travel_mm=0.5)
    lo = motion_ratio_at(stiff, -5.0)
    hi = motion_ratio_at(stiff, 5.0)
    dmr_dz = (hi[0] - lo[0]) / (hi[1] - lo[1])
    predicted = mr.rod_rate_N_per_mm * mr.motion_ratio ** 2 + mr.design_force_N * dmr_dz
    assert dmr_dz > 0  # a rising-rate rocker
    assert predicted <= mr.wheel_rate_N_per_mm <= 1.01 * predicted, (predicted, mr.wheel_rate_N_per_mm)


def motion_ratio_at(model, z_mm, h=0.5):
    """(local motion ratio, dZ) at wheel-pad travel ``z_mm``: central difference of the spring's
    deformation against dZ."""
    base = solve(model, LoadCase(wheel_travel_mm=z_mm))
    a = solve(model, LoadCase(wheel_travel_mm=z_mm - h), start=base)
    b = solve(model, LoadCase(wheel_travel_mm=z_mm + h), start=base)
    assert a.converged and b.converged
    ch = "spring.deformation_mm"
    return (b.channels[ch] - a.channels[ch]) / (b.channels["dZ_mm"] - a.channels["dZ_mm"]), base.channels["dZ_mm"]


def test_rocker_turns_about_its_pivot_axis(model):
    """In bump the rocker turns about the pivot bushing's local x axis (the declared pivot axis),
    and the pivot point stays put (rigid in translation)."""
    r = solve(model, LoadCase(wheel_travel_mm=30.0))
    assert r.converged
    _, R, _ = r.body_pose("rocker")
    ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(ang))
    n = model.bushing("rocker_pivot").orientation[:, 0]
    assert math.degrees(ang) > 10  # about 30 mm * 0.74 / 100 mm of spring arm: 12.5 deg
    assert abs(axis @ n) > math.cos(math.radians(0.1))
    pivot = r.hardpoints_mm["rocker/RP"]
    assert np.linalg.norm(pivot - model.hardpoints["RP"]) < 0.5  # 1e5 N/mm under ~ 20 kN


def test_motion_ratio_from_the_bounce_rows_matches_the_helper(model):
    """The bounce sequence's rows (the CSV's channels) give the same motion ratio by a line fit
    over +-20 mm of travel as the central difference at the design position: the motion ratio is
    nearly linear in travel, so a symmetric window fits its centre value (within 0.5 %)."""
    rows = []
    for s in iter_steps(model, "bounce.yaml", compliance=False):
        assert s.converged
        rows.append({**{k: repr(v) for k, v in s.inputs.items()}, **{k: repr(v) for k, v in s.channels.items()},
                     "converged": "true"})
    fit = motion_ratio_from_rows(rows, "spring")
    assert fit["n_points"] == 18 and fit["r2"] > 0.999  # 9 steps of 5 mm in the window, up and down
    assert fit["value"] == pytest.approx(motion_ratio(model).motion_ratio, rel=5e-3)
    assert motion_ratio_from_rows(rows[:1], "spring")["value"] is None


def _pullrod_text():
    """The same corner with a PULLROD: from the upper wishbone, next to the upper ball joint, down
    and inboard to a rocker low on the chassis (pivot axis along X); the spring lies along the floor
    from the rocker outward. In bump the pullrod pulls the rocker round and the spring compresses."""
    data = yaml.safe_load(resolve_resource(MODEL, "config").read_text())
    hp = data["hardpoints"]
    for k in ("PRw", "PRr", "RP", "RS", "Sc"):
        del hp[k]
    hp.update({"PLw": [-10, 690, 500], "PLr": [0, 77, 217.5], "RP": [0, 120, 150], "RS": [0, 120, 250],
               "Sc": [0, 330, 250]})
    data["bodies"]["upper_arm"]["points"] = ["UAFc", "UARc", "UAW", "PLw"]
    data["bodies"]["lower_arm"]["points"] = ["LAFc", "LARc", "LAW"]
    data["bodies"]["rocker"] = {"points": ["RP", "PLr", "RS"], "reference": "RP"}
    rods = data["spring_rods"]
    del rods["pushrod"]
    rods["pullrod"] = {"role": "link", "ends": ["PLw", "PLr"], "axial": {"type": "linear", "rate": 32000}}
    rods["spring"]["preload"] = {"force_N": 5000}
    bu = data["bushings"]
    del bu["PRw"], bu["PRr"]
    bu["PLw"] = {"connects": ["upper_arm", "pullrod"], "at": "PLw", "stiffness": "ball_joint"}
    bu["PLr"] = {"connects": ["rocker", "pullrod"], "at": "PLr", "stiffness": "ball_joint"}
    bu["rocker_pivot"]["orientation_deg"] = [0, 0, 0]
    data["name"] = "pullrod_double_wishbone"
    return yaml.safe_dump(data, sort_keys=False)


def test_pullrod_motion_ratio_equals_its_lever_geometry():
    """The same model machinery with a pullrod (in tension, from the upper wishbone): the solver's
    motion ratio equals the hand formula on the stiffened variant within 1e-4 (as for the
    pushrod), and the pullrod is in tension."""
    m = model_from_text(_pullrod_text(), "pullrod.yaml")
    assert spring_rod_name(m) == "spring"
    stiff = _stiffened(m, 1e4)
    mr = motion_ratio(stiff)
    P = {k: np.asarray(v, float) for k, v in m.hardpoints.items()}
    hand, rod_ratio, lever = hand_motion_ratio(P, "upper", "PLw", "PLr", "RP", np.array([1.0, 0, 0]), "RS", "Sc")
    assert rod_ratio < 0 < mr.motion_ratio  # the rod end moves away from the rocker: a pull
    assert mr.motion_ratio == pytest.approx(hand, rel=1e-4)
    r = solve(m, LoadCase(wheel_travel_mm=0.0))
    assert r.converged and r.channels["pullrod.force_N"] < 0  # compression positive: tension


def test_spring_rod_name_says_what_is_ambiguous(model):
    assert spring_rod_name(model) == "spring"
    assert spring_rod_name(load_model("macpherson.yaml")) == "strut"
    with pytest.raises(ValueError, match="no spring rod 'damper'.*pushrod"):
        spring_rod_name(model, "damper")
