"""rosbag2 bags without ROS: writing (MCAP or sqlite3), reading, recovery, time series.

Depends on ``rosbags``, ``mcap`` (to read bags that were never closed) and numpy,
not on ROS, so bags are written by the recorder node and analysed offline by the
same code.
"""

from fracpd_ros.bag.errors import BagError
from fracpd_ros.bag.reader import BagInfo, BagReader, RawMessage, TopicInfo, recover_bag
from fracpd_ros.bag.writer import (
    FLUSH_INTERVAL_S,
    BagWriter,
    StorageFormat,
    jazzy_typestore,
)

__all__ = [
    "FLUSH_INTERVAL_S",
    "BagError",
    "BagInfo",
    "BagReader",
    "BagWriter",
    "RawMessage",
    "StorageFormat",
    "TopicInfo",
    "jazzy_typestore",
    "recover_bag",
]
