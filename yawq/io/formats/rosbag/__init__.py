"""The ROS bag formats: ROS 1 ``.bag`` files (:data:`ROS1_BAG`) and ROS 2 bags
(:data:`ROS2_BAG`), read by :mod:`.bag` (imported when a bag is read; the bag located
and opened by :mod:`.file`, ROS 2 sqlite3 storage read directly by :mod:`.ros2_direct`
where it can, message types in :mod:`.bag_types`). rosbags checks the bags' own
integrity, so there is no ``salvage``."""

from __future__ import annotations

from pathlib import Path

from yawq.io.formats.message_log import MessageLogReader, MetadataReader, RawReader
from yawq.io.raw import LogInventory

#: the file that makes a folder one ROS 2 bag
ROS2_METADATA = "metadata.yaml"


class BagReader(MessageLogReader):
    """A ROS bag format."""

    def backend(self) -> tuple[RawReader, MetadataReader]:
        from yawq.io.formats.rosbag import bag

        return bag.read_bag, bag.bag_metadata

    def inventory(self, path: str) -> LogInventory:
        from yawq.io.formats.rosbag.bag import inventory_bag

        return inventory_bag(path)


class Ros1BagReader(BagReader):
    """ROS 1 (v2.0) ``.bag`` files."""

    name = "bag"
    suffixes = (".bag",)
    magic = (b"#ROSBAG",)


class Ros2BagReader(BagReader):
    """ROS 2 bags: a folder with ``metadata.yaml`` (sqlite3 or mcap storage), or a bare
    ``.db3`` file (a folder of them without ``metadata.yaml`` is not one bag: its files
    are logs of their own)."""

    name = "ros2"
    suffixes = (".db3",)
    magic = (b"SQLite format 3",)

    def claims_folder(self, path: Path) -> bool:
        return (path / ROS2_METADATA).exists()


ROS1_BAG = Ros1BagReader()
ROS2_BAG = Ros2BagReader()
