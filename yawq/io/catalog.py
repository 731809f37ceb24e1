"""The log formats by name, cheap to import: no reader (nor numpy or pyarrow) is
loaded, so the command line can offer ``--format``'s choices at start-up.

:data:`READERS` is the one list of formats: each ``--format`` name, in the order
detection tries them, with where its :class:`~yawq.io.protocol.LogReader` lives
(``module:object``); :data:`yawq.io.readers.REGISTRY` imports them.
"""

from __future__ import annotations

#: every format by its ``--format`` name, in detection order: its reader's module and object
READERS: dict[str, str] = {
    "csv": "yawq.io.formats.table:CSV",
    "parquet": "yawq.io.formats.table:PARQUET",
    "mcap": "yawq.io.formats.mcap:MCAP",
    "bag": "yawq.io.formats.rosbag:ROS1_BAG",
    "ros2": "yawq.io.formats.rosbag:ROS2_BAG",
    "mdf": "yawq.io.formats.mdf:MDF",
    "can": "yawq.io.formats.can:CAN",
    "vbo": "yawq.io.formats.vbo:VBO",
}
#: the ``--format`` names, in detection order
FORMATS = tuple(READERS)
