"""Measured K&C data: tables as rigs export them, channel maps, and measured tests as sequences
(docs/correlation.md). No ROS here; the commands are ``virtual-kc run --measured``,
``virtual-kc compare`` and ``virtual-kc fit``."""
from .channel_map import ChannelMap, ColumnMap, load_channel_map
from .measured import MeasuredTest, WheelSide, load_measured
from .tables import read_table

__all__ = ["ChannelMap", "ColumnMap", "load_channel_map", "MeasuredTest", "WheelSide", "load_measured", "read_table"]
