"""The ``rig`` node's ROS parameters as ``ros2 param`` shows them.

At start-up the rig declares one parameter per option (virtual_kc.ros.rig.PARAMETERS) and reads
what came in through ``--ros-args -p``. Once the run's settings are fixed (an option wins over a
parameter; model and run folder resolved), :func:`hold_in_effect` sets every parameter to the
value in effect and locks it:

- parameters that cannot change during a run are read-only, so ``ros2 param set`` is refused
  with rclpy's reason (``Trying to set a read-only parameter: sequence.``);
- the parameters in :data:`DYNAMIC` stay writable, are checked (a bad value is refused with the
  reason) and take effect through the ``on_change`` callback.

Nothing here imports rclpy at module import (``rig --help`` needs no ROS).
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping

__all__ = ["DYNAMIC", "READ_ONLY_NOTE", "check_value", "hold_in_effect"]

#: Parameters that take effect while the rig runs: ``rate`` paces the steps still to come,
#: ``hold`` keeps the rig up after the last step (false ends a hold).
DYNAMIC = ("rate", "hold")
READ_ONLY_NOTE = "read-only: fixed when the run starts (restart the rig to change it)"


def check_value(name: str, value: Any) -> str | None:
    """Why ``value`` cannot be set on the dynamic parameter ``name`` (None: it can)."""
    if name == "rate":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"rate must be a number of steps per second, got {value!r}"
        if not math.isfinite(value) or value < 0:
            return f"rate must be >= 0 Hz (0: as fast as the solver goes), got {value!r}"
    elif name == "hold":
        if not isinstance(value, bool):
            return f"hold must be true or false, got {value!r}"
    return None


def hold_in_effect(node: Any, values: Mapping[str, Any], descriptions: Mapping[str, str],
                   on_change: Callable[[str, Any], None]) -> None:
    """Set each declared parameter ``values[name]`` (the value in effect) and lock it.

    ``descriptions``: name -> text for ``ros2 param describe`` (the option's help). Read-only
    unless in :data:`DYNAMIC`; a set of a dynamic one is checked (:func:`check_value`; an
    integer ``rate`` becomes a float, as ``ros2 param set rate 50`` sends one) and then passed
    to ``on_change(name, value)``, in the thread that spins the node."""
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
    from rclpy.parameter import Parameter

    for name, value in values.items():
        param = Parameter(name, value=value)
        node.set_parameters([param])  # still dynamically typed and writable here
        dynamic = name in DYNAMIC
        text = descriptions.get(name, "")
        node.set_descriptor(name, ParameterDescriptor(
            type=param.type_.value, read_only=not dynamic,
            description=text, additional_constraints="" if dynamic else READ_ONLY_NOTE))

    def pre_set(params):
        return [Parameter(p.name, value=float(p.value))
                if p.name == "rate" and p.type_ == Parameter.Type.INTEGER else p for p in params]

    def on_set(params):
        for p in params:
            if p.name in DYNAMIC:
                reason = check_value(p.name, p.value)
                if reason is not None:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def post_set(params):
        for p in params:
            if p.name in DYNAMIC:
                on_change(p.name, p.value)

    node.add_pre_set_parameters_callback(pre_set)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)
