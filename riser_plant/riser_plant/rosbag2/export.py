"""Exporting a bag: a CSV per topic (every numeric field), and the run it recorded as riser-hil's outputs."""
from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path
from typing import Optional
from collections.abc import Sequence

import numpy as np

from ..assemble import Rows
from .errors import BagError
from .metadata import NS_PER_S
from .reader import Bag


def stamp_ns(msg) -> Optional[int]:
    """The header stamp (or the clock of rosgraph_msgs/Clock) of a decoded message, in ns; None if it has none."""
    t = getattr(getattr(msg, "header", None), "stamp", None) or getattr(msg, "clock", None)
    return None if t is None else int(t.sec) * NS_PER_S + int(t.nanosec)


def flatten(msg, prefix: str = "") -> dict[str, float]:
    """Every numeric field of a decoded message as {dotted.name[i]: value}; headers and strings are left out
    (the stamp is its own column). JointState values are named by `name` (position.p_tip ...)."""
    out: dict[str, float] = {}
    names = list(getattr(msg, "name", []) or []) if type(msg).__name__.endswith("JointState") else []
    for f in dataclasses.fields(msg):
        value, key = getattr(msg, f.name), prefix + f.name
        if f.name == "header" or isinstance(value, str):
            continue
        if isinstance(value, (bool, int, float, np.number)):
            out[key] = float(value)
        elif isinstance(value, np.ndarray):
            if names and len(names) == len(value):
                out.update({f"{key}.{n}": float(v) for n, v in zip(names, value)})
            else:
                out.update({f"{key}[{i}]": float(v) for i, v in enumerate(value)})
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if dataclasses.is_dataclass(item):
                    out.update(flatten(item, f"{key}[{i}]."))
                elif not isinstance(item, str):
                    out[f"{key}[{i}]"] = float(item)
        elif dataclasses.is_dataclass(value):
            out.update(flatten(value, key + "."))
    return out


def topic_csv_name(topic: str) -> str:
    return topic.strip("/").replace("/", "_") + ".csv"


def export_csv(bag: Bag, out: Path, topics: Optional[Sequence[str]] = None) -> list[Path]:
    """One CSV per topic: stamp [s] (simulation time), log_time [s] (receive wall time), then every numeric field."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for topic in topics or list(bag.topics):
        rows, columns = [], {}
        diagnostic = bag.topics[topic].msgtype == DIAGNOSTIC_ARRAY
        for log_ns, msg in bag.decoded(topic):
            st = stamp_ns(msg)
            head = {"stamp": math.nan if st is None else st / NS_PER_S, "log_time": log_ns / NS_PER_S}
            for row in (diagnostic_rows(head, msg) if diagnostic else [{**head, **flatten(msg)}]):
                columns.update(dict.fromkeys(row))
                rows.append(row)
        path = out / topic_csv_name(topic)
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            for row in rows:
                writer.writerow([cell(row.get(c, math.nan)) for c in columns])
        paths.append(path)
    return paths


DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"


def diagnostic_rows(head: dict, msg) -> list[dict]:
    """A DiagnosticArray as one row per status: name, level (0 OK, 1 WARN, 2 ERROR, 3 STALE), message,
    hardware_id, then every KeyValue as its own column (text, as published)."""
    return [{**head, "name": s.name, "level": int(s.level), "message": s.message, "hardware_id": s.hardware_id,
             **{kv.key: kv.value for kv in s.values}} for s in msg.status]


def cell(value) -> str:
    """A CSV cell: numbers with repr precision, text as it is."""
    return value if isinstance(value, str) else repr(value)



def run_rows(bag: Bag) -> Rows:
    """The monitoring messages of a recorded riser-hil run, as riser-hil collects them live (assemble.Rows)."""
    from riser_msgs_py import contract as c  # the topic names

    for topic in (c.PLANT_STATE, c.CONTROLLER_STATE, c.PROFILE):
        if not bag.topics.get(topic) or not bag.topics[topic].count:
            raise BagError(f"{bag.folder} has no {topic} messages: a run export needs {c.PLANT_STATE}, "
                           f"{c.CONTROLLER_STATE} and {c.PROFILE} (record a riser-hil run)")
    rows = Rows()
    for _, m in bag.decoded(c.PLANT_STATE):
        rows.plant[stamp_ns(m)] = dict(zip(m.name, map(float, m.position)))
    for _, m in bag.decoded(c.CONTROLLER_STATE):
        rows.controller[stamp_ns(m)] = dict(zip(m.name, map(float, m.position)))
    for _, m in bag.decoded(c.PROFILE):
        rows.profiles[stamp_ns(m)] = [ps.pose.position.x for ps in m.poses]
    if c.PLANT_METRICS in bag.topics:
        for _, m in bag.decoded(c.PLANT_METRICS):
            rows.add_metrics(dict(zip(m.name, map(float, m.position))))
    return rows


def profile_positions(bag: Bag) -> np.ndarray:
    """Node positions s_i [m] of the recorded profile (its z = s - w)."""
    from riser_msgs_py import contract as c

    _, first = next(iter(bag.decoded(c.PROFILE)))
    z = np.array([ps.pose.position.z for ps in first.poses])
    return z - z.min()
