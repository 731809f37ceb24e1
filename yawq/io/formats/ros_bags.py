"""ROS 1 ``.bag`` files and ROS 2 bags (:mod:`yawq.io.ros_bag`, imported when a bag is
read). rosbags checks the bags' own integrity, so there is no ``salvage``."""

from __future__ import annotations

from pathlib import Path

from yawq.io.formats.message_log import MessageLogReader, MetadataReader, RawReader
from yawq.io.raw import LogInventory


class BagReader(MessageLogReader):
    """A ROS bag format."""

    def backend(self) -> tuple[RawReader, MetadataReader]:
        from yawq.io import ros_bag

        return ros_bag.read_bag, ros_bag.bag_metadata

    def inventory(self, path: str) -> LogInventory:
        from yawq.io.ros_bag import inventory_bag

        return inventory_bag(path)


class Ros1BagReader(BagReader):
    """ROS 1 (v2.0) ``.bag`` files."""

    name = "bag"
    suffixes = (".bag",)
    magic = (b"#ROSBAG",)


class Ros2BagReader(BagReader):
    """ROS 2 bags: a folder with ``metadata.yaml`` (sqlite3 or mcap storage), or a bare
    ``.db3`` file."""

    name = "ros2"
    suffixes = (".db3",)
    magic = (b"SQLite format 3",)

    def claims_folder(self, path: Path) -> bool:
        return (
            (path / "metadata.yaml").exists() or any(path.glob("*.db3")) or any(path.glob("*.mcap"))
        )


ROS1_BAG = Ros1BagReader()
ROS2_BAG = Ros2BagReader()
