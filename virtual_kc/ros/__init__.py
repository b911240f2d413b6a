"""ROS 2 nodes of virtual_kc: ``rig`` (runs a K&C sequence and publishes it) and ``replay``
(republishes a recorded run). Nothing here imports rclpy at module import time, so ``--help``
works without a ROS environment."""
