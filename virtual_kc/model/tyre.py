"""``wheel.tyre``: the tyre's vertical rate, what a rig's wheel pad pushes through.

    wheel: {carrier: upright, centre: WC, contact_patch: CP, tyre: {vertical_rate_N_per_mm: 250}}

With it, a wheel pad in displacement control (``wheel_travel_mm``) acts on the contact patch
through a spring of that rate instead of the rig's stiff pad (1e6 N/mm,
:data:`virtual_kc.solver.loads.PAD_RATE_N_per_mm`): ``wheel_travel_mm`` is then the travel of the
ground under the tyre, the pad force the tyre's vertical force, and ``ride_rate`` (pad force per mm
of pad travel) the wheel rate in series with the tyre, 1 / (1 / wheel rate + 1 / tyre rate). The
wheel rate (per mm of wheel-centre travel) is unchanged. Without ``tyre`` nothing changes.
"""
from __future__ import annotations

TYRE_KEYS = ("vertical_rate_N_per_mm",)


def tyre_rate(wheel_field):
    """The ``tyre: {vertical_rate_N_per_mm}`` of a wheel's field (N/mm), or None when absent."""
    if not wheel_field.has("tyre"):
        return None
    tf = wheel_field.get("tyre")
    tf.mapping("a tyre: {vertical_rate_N_per_mm: N/mm}")
    tf.check_keys(TYRE_KEYS, TYRE_KEYS)
    return tf.get("vertical_rate_N_per_mm").number("a positive tyre vertical rate in N/mm (200 to 400 for a car)",
                                                   positive=True, max_abs=1e6)


__all__ = ["TYRE_KEYS", "tyre_rate"]
