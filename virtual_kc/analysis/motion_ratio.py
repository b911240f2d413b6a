"""The motion ratio of a spring rod: how far the spring moves per unit of wheel travel.

Definition (the one this package reports everywhere): at the design position of the bounce
test (the wheel pad holding the contact patch at zero travel, spring preloads applied, nothing
else), the motion ratio of spring rod ``s`` is

    MR = -dL_s / dz = d ua_s / dz      (mm of spring per mm of wheel travel, spring / wheel)

where ``L_s`` is the spring's own length (design length minus its axial deformation ``ua_s``,
positive in compression, so the deflection of its end bushings is not counted) and ``z`` is the
wheel-centre vertical displacement ``dZ_mm`` (bump positive), the abscissa of every vertical K&C
gradient. The sign makes it positive for a spring that compresses in bump. With a linear spring
of rate ``k`` and rigid links, the spring alone gives the wheel a rate of ``k * MR**2`` (virtual
work); the solver's wheel rate adds what the bushings, the preload acting through the changing
geometry and every other element contribute.

Two ways to get it, both functions of a model or of rows (no state, no ROS):

- :func:`motion_ratio`: three solves (design, design +- ``travel_mm``) and a central difference;
- :func:`motion_ratio_from_rows`: a least-squares line through the rows of a bounce run
  (``results.csv`` or the StepRecord channels), over a window of wheel travel, like the other
  vertical gradients (:mod:`virtual_kc.kc.gradients`).

Units: mm, N; the frame is the vehicle frame (X forward, Y left, Z up).
"""
from __future__ import annotations

from dataclasses import dataclass

from .line_fit import linear_fit


@dataclass(frozen=True)
class MotionRatio:
    """The motion ratio of one spring rod at the design position (see the module docstring)."""

    rod: str  # spring rod name
    motion_ratio: float  # -dL/dz = d ua / d dZ, mm/mm (positive: the spring compresses in bump)
    wheel_rate_N_per_mm: float  # d pad_force_N / d dZ_mm from the same solves
    rod_rate_N_per_mm: float  # the rod's axial rate dFa/dua at the design state
    travel_mm: float  # half the wheel-travel step of the central difference
    design_force_N: float  # the rod's axial force at the design state (compression positive)
    converged: bool  # all three solves converged

    @property
    def dlength_dtravel(self) -> float:
        """d(spring length)/d(wheel travel), mm/mm: minus the motion ratio."""
        return -self.motion_ratio

    @property
    def spring_wheel_rate_N_per_mm(self) -> float:
        """The wheel rate the spring alone would give through rigid links: ``k * MR**2``, N/mm."""
        return self.rod_rate_N_per_mm * self.motion_ratio ** 2


def spring_rod_name(model, rod: str | None = None) -> str:
    """``rod`` if the model has a spring rod of that name, else the model's one spring rod with
    role ``spring`` (or, with none, its one ``strut``: a MacPherson strut carries the spring).
    Raises ValueError naming the candidates when that is not unambiguous."""
    names = [s.name for s in model.spring_rods]
    if rod is not None:
        if rod not in names:
            raise ValueError(f"no spring rod {rod!r} in model {model.name!r}; it has {', '.join(names) or 'none'}")
        return rod
    springs = [s.name for s in model.spring_rods if s.role == "spring"] or \
        [s.name for s in model.spring_rods if s.role == "strut"]
    if len(springs) != 1:
        raise ValueError(f"model {model.name!r} has {len(springs)} spring rods with role 'spring' (or 'strut') "
                         f"({', '.join(springs) or 'none'}); name the rod (one of {', '.join(names) or 'none'})")
    return springs[0]


def motion_ratio(model, rod: str | None = None, travel_mm: float = 0.5, options=None) -> MotionRatio:
    """The motion ratio of spring rod ``rod`` (default: the model's spring) at the design position.

    Solves the bounce test's design state (``wheel_travel_mm=0``, preloads applied) and the states
    at ``+-travel_mm`` of wheel-pad travel (warm-started from it), and takes central differences of
    the rod's axial deformation and of the pad force against the wheel-centre ``dZ_mm``. The
    truncation error is of order ``travel_mm**2`` times the curvature of the spring's travel, so
    0.5 mm is small travel for any real suspension.
    """
    from ..solver import LoadCase
    from .result import solve
    from ..solver.newton import DEFAULT_OPTIONS
    if not travel_mm > 0:
        raise ValueError(f"travel_mm must be positive, got {travel_mm!r}")
    name = spring_rod_name(model, rod)
    opts = options or DEFAULT_OPTIONS
    design = solve(model, LoadCase(wheel_travel_mm=0.0), options=opts)
    up = solve(model, LoadCase(wheel_travel_mm=travel_mm), start=design, options=opts)
    down = solve(model, LoadCase(wheel_travel_mm=-travel_mm), start=design, options=opts)
    dz = up.channels["dZ_mm"] - down.channels["dZ_mm"]
    dua = up.channels[f"{name}.deformation_mm"] - down.channels[f"{name}.deformation_mm"]
    dF = up.channels["pad_force_N"] - down.channels["pad_force_N"]
    spring = model.spring_rod(name)
    ua0 = design.channels[f"{name}.deformation_mm"]
    h = 1e-3
    rate = float(spring.axial(ua0 + h) - spring.axial(ua0 - h)) / (2 * h)
    return MotionRatio(name, dua / dz, dF / dz, rate, float(travel_mm),
                       design.channels[f"{name}.force_N"],
                       bool(design.converged and up.converged and down.converged))


def motion_ratio_from_rows(rows, rod: str, window_mm: float = 20.0, centre_mm: float = 0.0) -> dict:
    """Motion ratio of spring rod ``rod`` fitted to the rows of a wheel-travel sweep.

    ``rows``: mappings (``results.csv`` rows as strings, or StepRecord-like dicts of numbers) with
    ``wheel_travel_mm``, ``dZ_mm`` and ``<rod>.deformation_mm``; only converged rows count (a
    ``converged`` field, when present, must be true) whose ``wheel_travel_mm`` is within
    ``window_mm`` of ``centre_mm``. Returns ``{"value", "r2", "n_points", "window_mm"}``: the
    least-squares slope of the rod's deformation against ``dZ_mm`` (the window's default, +-20 mm,
    is the vertical gradients' window), or ``value`` None with fewer than two distinct points.
    """
    key = f"{rod}.deformation_mm"
    x, y = [], []
    for r in rows:
        conv = r.get("converged", True)
        if conv not in (True, "true", "True"):
            continue
        if "wheel_travel_mm" not in r or key not in r or "dZ_mm" not in r:
            continue
        if abs(float(r["wheel_travel_mm"]) - centre_mm) > window_mm * (1 + 1e-9):
            continue
        x.append(float(r["dZ_mm"]))
        y.append(float(r[key]))
    out = {"value": None, "r2": None, "n_points": len(x), "window_mm": float(window_mm)}
    if len(set(x)) >= 2:
        f = linear_fit(x, y)
        out.update(value=f["slope"], r2=f["r2"])
    return out




# ------------------------------------------------------------------------------------------------
# Fitting (pure functions of the rows)
# ------------------------------------------------------------------------------------------------


__all__ = ["MotionRatio", "motion_ratio", "motion_ratio_from_rows", "spring_rod_name"]
