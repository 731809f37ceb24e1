"""The log formats, one :class:`~yawq.io.protocol.LogReader` each.

* :mod:`~yawq.io.formats.table`: CSV and Parquet (columns → signals);
* :mod:`~yawq.io.formats.mcap`: MCAP (a package: the reader, the file's scan and
  CRC checks, the message decoders);
* :mod:`~yawq.io.formats.rosbag`: ROS 1 ``.bag`` files and ROS 2 bags (a package);
* :mod:`~yawq.io.formats.mdf`: ASAM MDF;
* :mod:`~yawq.io.formats.message_log`: what the message-log formats share (a
  channel map of topics and fields, alignment on one time base).

Adding a format is one module here with an object satisfying
:class:`~yawq.io.protocol.LogReader` and one entry in
:data:`yawq.io.catalog.READERS` (which :data:`yawq.io.readers.REGISTRY` imports).
"""
