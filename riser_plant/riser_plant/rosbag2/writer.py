"""Writing a rosbag2 MCAP bag: channels with Jazzy schemas, raw CDR messages, a chunk closed by every flush."""
from __future__ import annotations

from pathlib import Path
from typing import Optional
from collections.abc import Sequence

import yaml
from riser_core.yamlio import safe_load

from .errors import BagError
from .metadata import Topic, metadata_dict, typestore, write_metadata


def check_bag_parent(folder: Path, flag: str = "bag") -> None:
    """A new bag folder can be made at `folder`: its parent is (or can be made) a writable directory; BagError
    (one line) otherwise, before anything is recorded."""
    from riser_core.errors import ConfigError
    from riser_core.runs.outputs import prepare_output_dir

    try:
        prepare_output_dir(Path(folder).resolve().parent, f"{flag} {folder}: its folder")
    except ConfigError as exc:
        raise BagError(str(exc)) from None


class BagWriter:
    """Writes a rosbag2 MCAP bag: topics, raw CDR messages with their log times, flush() closes a chunk."""

    def __init__(self, folder: Path, mcap_file: Optional[Path] = None, custom_data: Optional[dict] = None) -> None:
        """A new bag in `folder` (which must not exist), or, with `mcap_file`, a file in an existing folder."""
        from mcap.writer import CompressionType, Writer

        self.folder = Path(folder)
        if mcap_file is None:
            if self.folder.exists():
                raise BagError(f"{self.folder} exists already; a bag is never overwritten: choose a new path")
            check_bag_parent(self.folder)
            self.folder.mkdir(parents=True)
            mcap_file = self.folder / f"{self.folder.name}_0.mcap"
        self.file = Path(mcap_file)
        self.stream = open(self.file, "xb")
        self.mcap = Writer(self.stream, compression=CompressionType.ZSTD)
        self.mcap.start(profile="ros2", library="riser_plant.rosbag2")
        self.custom_data = dict(custom_data or {})
        self.schemas: dict[str, int] = {}
        self.topics: dict[int, Topic] = {}

    def add_topic(self, name: str, msgtype: str, qos: Sequence[dict]) -> int:
        """A channel for `name` with the Jazzy definition of `msgtype`; returns its id for write()."""
        ts = typestore()
        if msgtype not in ts.fielddefs:
            raise BagError(f"unknown message type '{msgtype}' (not in the ROS 2 Jazzy type store)")
        msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
        return self.add_channel(name, msgtype, "ros2msg", msgdef.encode(),
                                {"offered_qos_profiles": yaml.safe_dump(list(qos), sort_keys=False),
                                 "topic_type_hash": ts.hash_rihs01(msgtype)})

    def add_channel(self, name: str, msgtype: str, schema_encoding: str, schema: bytes, metadata: dict) -> int:
        """A channel with an explicit schema and channel metadata (used to copy a bag's channels)."""
        if msgtype not in self.schemas:
            self.schemas[msgtype] = self.mcap.register_schema(msgtype, schema_encoding, schema)
        cid = self.mcap.register_channel(name, "cdr", self.schemas[msgtype], metadata)
        self.topics[cid] = Topic(name, msgtype, safe_load(metadata.get("offered_qos_profiles", "[]")) or [],
                                 metadata.get("topic_type_hash", ""))
        return cid

    @property
    def count(self) -> int:
        """Messages written so far, every topic (as Bag.count of the reader)."""
        return sum(t.count for t in self.topics.values())

    def write(self, channel: int, log_ns: int, data: bytes) -> None:
        topic = self.topics[channel]
        topic.count += 1
        topic.first_ns = log_ns if topic.first_ns is None else min(topic.first_ns, log_ns)
        topic.last_ns = log_ns if topic.last_ns is None else max(topic.last_ns, log_ns)
        self.mcap.add_message(channel, log_time=log_ns, data=data, publish_time=log_ns)

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS: a killed process keeps everything written so far."""
        self.mcap.flush()

    def close(self) -> None:
        """Summary, footer, rosbag2's metadata record and metadata.yaml."""
        info = metadata_dict(self.file.name, list(self.topics.values()), self.custom_data)
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        self.mcap.finish()
        self.stream.close()
        write_metadata(self.folder, info)
