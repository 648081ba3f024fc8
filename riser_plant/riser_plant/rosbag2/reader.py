"""Reading a rosbag2 MCAP bag record by record (a truncated file up to its last complete chunk), recovery, info."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional
from collections.abc import Iterable, Iterator, Sequence

import yaml

from .errors import BagError
from .metadata import METADATA_FILE, NS_PER_S, PARAMS_FILE, Topic, custom_data_of, metadata_dict, typestore, write_metadata
from .writer import BagWriter


def select_topics(allowed: Sequence[str], topics: Sequence[str] = (), exclude: Sequence[str] = ()) -> list[str]:
    """`topics` (all of `allowed` if empty) minus `exclude`; a name not in `allowed` is a BagError."""
    for name in (*topics, *exclude):
        if name not in allowed:
            raise BagError(f"unknown topic '{name}'; allowed: {', '.join(allowed)}")
    chosen = [t for t in (topics or allowed) if t not in exclude]
    if not chosen:
        raise BagError("no topic left to use after --exclude")
    return chosen


@dataclass
class Bag:
    """A bag opened for reading: its topics and counts from one pass over the complete chunks of its file."""

    folder: Path
    file: Path
    topics: dict[str, Topic]
    complete: bool  # the file ends with a footer and metadata.yaml exists
    problem: str  # why it is not complete ("" if it is)
    custom_data: dict = field(default_factory=dict)
    schemas: dict = field(default_factory=dict)  # msgtype -> (encoding, data), for copying
    channel_metadata: dict = field(default_factory=dict)  # topic -> channel metadata, for copying

    @property
    def count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def start_ns(self) -> int:
        return min((t.first_ns for t in self.topics.values() if t.first_ns is not None), default=0)

    @property
    def end_ns(self) -> int:
        return max((t.last_ns for t in self.topics.values() if t.last_ns is not None), default=0)

    @property
    def params_file(self) -> Optional[Path]:
        """The recorded run's ROS 2 parameter file, if the recorder was given one."""
        path = self.folder / PARAMS_FILE
        return path if path.is_file() else None

    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time ns, CDR bytes) of every message in file (= receive) order."""
        wanted = set(self.topics if topics is None else topics)
        channels: dict[int, str] = {}
        for record in _records(self.file)[0]:
            kind = type(record).__name__
            if kind == "Channel":
                channels[record.id] = record.topic
            elif kind == "Message" and channels.get(record.channel_id) in wanted:
                yield channels[record.channel_id], record.log_time, record.data

    def decoded(self, topic: str) -> Iterator[tuple[int, object]]:
        """(log time ns, message) of one topic, decoded by rosbags' CDR deserializer."""
        ts, msgtype = typestore(), self.topics[topic].msgtype
        for _, log_ns, data in self.messages([topic]):
            yield log_ns, ts.deserialize_cdr(data, msgtype)


def _records(path: Path):
    """(records generator, state) of an MCAP file; state["problem"] says where and why reading stopped early.

    The generator ends quietly at the first incomplete or corrupt record: what it yielded before is whole
    (a chunk is yielded only when read completely and its CRC matches)."""
    from mcap.stream_reader import StreamReader

    state = {"problem": "", "footer": False}

    def gen():
        with open(path, "rb") as fh:
            reader = StreamReader(fh, validate_crcs=True, record_size_limit=1 << 31)
            it = reader.records
            while True:
                try:
                    record = next(it)
                except StopIteration:
                    return
                except Exception as exc:  # truncated or corrupt from here on
                    state["problem"] = f"unreadable after byte {fh.tell()} ({type(exc).__name__}{': ' if str(exc) else ''}{exc})"
                    return
                if type(record).__name__ == "Footer":
                    state["footer"] = True
                yield record

    return gen(), state


def _mcap_file(path: Path) -> tuple[Path, Path]:
    """(bag folder, its .mcap file) of a bag folder or of an .mcap file."""
    if not path.exists():
        raise BagError(f"no such bag: {path} (give a bag folder with metadata.yaml and a .mcap file, or a .mcap file)")
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path} is not a bag: expected a bag folder or a .mcap file")
        return path.parent, path
    files = sorted(path.glob("*.mcap"))
    if not files:
        other = "sqlite3 storage (.db3) is not supported, only MCAP" if list(path.glob("*.db3")) else \
            "it has no .mcap file"
        raise BagError(f"{path} is not an MCAP bag: {other}")
    if len(files) > 1:
        raise BagError(f"{path} has {len(files)} .mcap files; only one-file bags are supported")
    return path, files[0]


def open_bag(path: Path | str) -> Bag:
    """Read a bag's topics and counts; a truncated file is usable (see Bag.complete / Bag.problem)."""
    folder, file = _mcap_file(Path(path))
    with open(file, "rb") as fh:
        magic = fh.read(8)
    if magic != b"\x89MCAP0\r\n":
        raise BagError(f"{file} is not an MCAP file (it does not start with the MCAP magic bytes)")
    custom = {}
    meta_path = folder / METADATA_FILE
    if meta_path.is_file():
        try:
            meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
        except Exception as exc:
            raise BagError(f"{meta_path} is not a rosbag2 metadata file ({type(exc).__name__})") from None
        if not isinstance(meta, dict):
            raise BagError(f"{meta_path} is not a rosbag2 metadata file (rosbag2_bagfile_information is not a mapping)")
        custom = meta.get("custom_data") or {}
        if not isinstance(custom, dict):
            raise BagError(f"{meta_path}: custom_data is not a mapping")
    records, state = _records(file)
    topics: dict[str, Topic] = {}
    by_id: dict[int, Topic] = {}
    schemas: dict[int, tuple[str, str, bytes]] = {}
    channel_meta: dict[str, dict] = {}
    for record in records:
        kind = type(record).__name__
        if kind == "Schema":
            schemas[record.id] = (record.name, record.encoding, record.data)
        elif kind == "Channel":
            if record.topic not in topics:
                msgtype = schemas[record.schema_id][0] if record.schema_id in schemas else ""
                qos = yaml.safe_load(record.metadata.get("offered_qos_profiles", "[]")) or []
                topics[record.topic] = Topic(record.topic, msgtype, qos, record.metadata.get("topic_type_hash", ""))
                channel_meta[record.topic] = dict(record.metadata)
            by_id[record.id] = topics[record.topic]
        elif kind == "Message" and record.channel_id in by_id:
            t = by_id[record.channel_id]
            t.count += 1
            t.first_ns = record.log_time if t.first_ns is None else min(t.first_ns, record.log_time)
            t.last_ns = record.log_time if t.last_ns is None else max(t.last_ns, record.log_time)
    if not topics:
        raise BagError(f"{file} has no complete chunk with a topic in it: nothing can be read"
                       + (f" ({state['problem']})" if state["problem"] else ""))
    problem = state["problem"] or ("" if state["footer"] else "the file has no footer (the recorder did not close it)")
    if not problem and not meta_path.is_file():
        problem = "metadata.yaml is missing"
    return Bag(folder, file, topics, not problem, problem, custom,
               {name: (enc, data) for name, enc, data in schemas.values()}, channel_meta)


def recover(path: Path | str) -> tuple[Bag, str]:
    """Rewrite an incomplete bag from its complete chunks (summary, footer, metadata.yaml); returns (bag, what
    was done). The original file is kept next to it as `*.mcap.truncated`."""
    bag = open_bag(path)
    if bag.complete:
        return bag, f"{bag.folder} is complete: nothing to recover"
    if not bag.problem.startswith("metadata.yaml"):
        original = bag.file.with_name(bag.file.name + ".truncated")
        bag.file.replace(original)
        source = dataclasses.replace(bag, file=original)
        writer = BagWriter(bag.folder, mcap_file=bag.file, custom_data=bag.custom_data or custom_data_of(bag.folder))
        ids = {}
        for name, topic in bag.topics.items():
            encoding, schema = bag.schemas[topic.msgtype]
            ids[name] = writer.add_channel(name, topic.msgtype, encoding, schema, bag.channel_metadata[name])
        for name, log_ns, data in source.messages():
            writer.write(ids[name], log_ns, data)
        writer.close()
        done = f"rewrote {bag.count} messages from the complete chunks ({bag.problem}); original kept as {original.name}"
    else:
        write_metadata(bag.folder, metadata_dict(bag.file.name, list(bag.topics.values()), custom_data_of(bag.folder)))
        done = "rebuilt metadata.yaml"
    return open_bag(bag.folder), done


def _utc(ns: int) -> str:
    import datetime as dt

    return dt.datetime.fromtimestamp(ns / NS_PER_S, dt.UTC).strftime("%Y-%m-%d %H:%M:%S.%f UTC")


def info_text(bag: Bag) -> str:
    """What `riser-bag info` prints: file, duration, start and end (log time), and every topic."""
    size = bag.file.stat().st_size
    duration = (bag.end_ns - bag.start_ns) / NS_PER_S
    lines = [f"Bag:        {bag.folder}",
             f"File:       {bag.file.name} ({size / 1024:.1f} KiB, MCAP, zstd chunks)",
             f"State:      {'complete' if bag.complete else 'INCOMPLETE: ' + bag.problem + ' (riser-bag recover fixes it)'}",
             f"Duration:   {duration:.3f} s (receive time)",
             f"Start:      {_utc(bag.start_ns)} ({bag.start_ns / NS_PER_S:.6f})",
             f"End:        {_utc(bag.end_ns)} ({bag.end_ns / NS_PER_S:.6f})",
             f"Messages:   {bag.count}"]
    if bag.params_file:
        lines.append(f"Parameters: {bag.params_file.name}")
    width = max(len(n) for n in bag.topics)
    twidth = max(len(t.msgtype) for t in bag.topics.values())
    lines.append("Topics:")
    for t in bag.topics.values():
        rate = (t.count - 1) / ((t.last_ns - t.first_ns) / NS_PER_S) if t.count > 1 and t.last_ns > t.first_ns else 0.0
        lines.append(f"  {t.name:<{width}}  {t.msgtype:<{twidth}}  {t.count:>8} msgs  {rate:9.1f} Hz")
    return "\n".join(lines)
