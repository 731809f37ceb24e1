"""The log formats, one :class:`~yawq.io.protocol.LogReader` each.

* :mod:`~yawq.io.formats.table`: CSV and Parquet (columns → signals);
* :mod:`~yawq.io.formats.mcap_file`: MCAP;
* :mod:`~yawq.io.formats.ros_bags`: ROS 1 ``.bag`` files and ROS 2 bags;
* :mod:`~yawq.io.formats.message_log`: what the message-log formats share (a
  channel map of topics and fields, alignment on one time base).

Adding a format is one module here with an object satisfying
:class:`~yawq.io.protocol.LogReader` and one entry in
:data:`yawq.io.readers.REGISTRY`.
"""
