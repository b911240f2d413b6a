"""ROS 2 nodes of virtual_kc: ``rig`` (runs a K&C sequence and publishes it) and ``replay``
(republishes a recorded run). Nothing here imports rclpy at module import time, so ``--help``
works without a ROS environment."""


def strip_ros_args(argv):
    """argv without ``--ros-args ... [--]`` sections (what rclpy.utilities.remove_ros_args does),
    for argparse, without importing rclpy."""
    out, inside = [], False
    for a in argv:
        if a == "--ros-args":
            inside = True
        elif inside and a == "--":
            inside = False
        elif not inside:
            out.append(a)
    return out
