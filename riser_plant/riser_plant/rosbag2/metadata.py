"""rosbag2 metadata of a one-file MCAP bag (Jazzy, version 9): constants, QoS entries, metadata.yaml, types."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Optional
from collections.abc import Sequence

import yaml

VERSION = 9  # rosbag2 metadata version of Jazzy
STORAGE = "mcap"
PARAMS_FILE = "riser_params.yaml"
METADATA_FILE = "metadata.yaml"
NS_PER_S = 1_000_000_000


@lru_cache(maxsize=1)
def typestore():
    """rosbags' Jazzy type store: message definitions, RIHS01 hashes and the CDR decoder."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def qos_profile(history: str, depth: int, reliability: str, durability: str, liveliness: str = "system_default",
                deadline_ns: int = 0, lifespan_ns: int = 0, lease_ns: int = 0) -> dict:
    """One entry of rosbag2's offered_qos_profiles (version 9 layout); policy names in lower case."""
    def duration(ns: int) -> dict:
        return {"sec": int(ns // NS_PER_S), "nsec": int(ns % NS_PER_S)}

    return {"history": history.lower(), "depth": int(depth), "reliability": reliability.lower(),
            "durability": durability.lower(), "deadline": duration(deadline_ns), "lifespan": duration(lifespan_ns),
            "liveliness": liveliness.lower(), "liveliness_lease_duration": duration(lease_ns),
            "avoid_ros_namespace_conventions": False}


@dataclass
class Topic:
    """One topic of a bag: its type, QoS as recorded, and (when read) its message count and log-time range."""

    name: str
    msgtype: str
    qos: list[dict]
    type_hash: str
    count: int = 0
    first_ns: Optional[int] = None
    last_ns: Optional[int] = None


def metadata_dict(file_name: str, topics: Sequence[Topic], custom_data: dict) -> dict:
    """rosbag2_bagfile_information of a one-file MCAP bag (what rosbag2 Jazzy writes)."""
    firsts = [t.first_ns for t in topics if t.first_ns is not None]
    lasts = [t.last_ns for t in topics if t.last_ns is not None]
    start = min(firsts) if firsts else 0
    duration = (max(lasts) - start) if lasts else 0
    count = sum(t.count for t in topics)
    return {
        "version": VERSION,
        "storage_identifier": STORAGE,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos, "type_description_hash": t.type_hash},
             "message_count": t.count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()},
        "ros_distro": "jazzy",
    }


def write_metadata(folder: Path, info: dict) -> Path:
    """metadata.yaml, written to a temporary name first so it is never half-written."""
    path = folder / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    tmp.replace(path)
    return path


def custom_data_of(folder: Path) -> dict:
    """custom_data naming the stored parameter file, if the folder has one."""
    return {"riser_params": PARAMS_FILE} if (folder / PARAMS_FILE).is_file() else {}
