"""Bad input at every entry point: every CLI, node and file reader answers malformed input with
one line and a non-zero exit, never a traceback, and an unusable output path fails before any work.

Table-driven: the CLIs that need no ROS graph are called in-process (their `main`), the ROS entry points
(riser-twin, the nodes, the recorder) as real processes on ROS domain 153. Property-based (hypothesis): random
parameter values into params.merge and `--set`, random faults files, and random bytes, truncated and corrupted
MCAP files and metadata.yaml into the bag reader: only the project's documented error types come out."""
from __future__ import annotations

import io
import shutil
import string
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bag_helpers import ros_env
from riser_core.errors import ConfigError, RiserError
from riser_core.faults import FaultError, parse
from riser_core.params import default_params, merge, parse_set
from riser_plant import rosbag2

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "bags" / "paper_lockstep_3s"
VENV_BIN = Path(sys.executable).parent


def cases(tmp: Path) -> list[tuple[str, list[str], str]]:
    """(program, argv, what the one line must say) of every in-process entry point's bad input."""
    afile = tmp / "afile"
    afile.write_text("x")
    bad_yaml = tmp / "bad.yaml"
    bad_yaml.write_text("faults: [\n")
    noise = tmp / "noise.mcap"
    noise.write_bytes(b"\x00garbage\xff\xfe" * 10)
    run = ["run", "--controller", "none", "--duration", "0.1"]
    out = ["--out", str(tmp / "o")]
    return [
        ("riser-sim", [*run, "--out", str(afile)], "is a file; give a directory"),
        ("riser-sim", [*run, "--out", "/proc/riser/x"], "cannot write there"),
        ("riser-sim", ["compare", "--duration", "0.1", "--out", str(afile)], "is a file; give a directory"),
        ("riser-sim", [*run, *out, "--faults", str(tmp / "missing.yaml")], "cannot read faults file"),
        ("riser-sim", [*run, *out, "--faults", str(bad_yaml)], "not valid YAML"),
        ("riser-sim", [*run, *out, "--set", f"faults.file={afile}"], "expected a mapping with 'faults:'"),
        ("riser-sim", [*run, *out, "--set", "riser.EI=abc"], "riser.EI: expected a number, got 'abc'"),
        ("riser-sim", [*run, *out, "--set", "riser.EI"], "expected key=value"),
        ("riser-sim", [*run, *out, "--params", str(tmp / "missing.yaml")], "cannot read parameter file"),
        ("riser-sim", [*run, *out, "--params", str(bad_yaml)], "not valid YAML"),
        ("riser-sim", [*run, *out, "--params", str(noise)], "cannot read parameter file"),
        ("riser-sim", [*run, *out, "--params", str(tmp)], "cannot read parameter file"),
        ("riser-sim", [*run, *out, "--faults", str(noise)], "cannot read faults file"),
        ("riser-sim", ["run", "--controller", "none", "--duration", "-1", *out], "duration must be a positive number"),
        ("riser-sim", ["params", "--set", "nokey=1"], "unknown parameter 'nokey'"),
        ("riser-sim", ["run", "--duration", "x", *out], "argument --duration: invalid float value"),
        ("riser-bag", ["info", str(noise)], "is not an MCAP file"),
        ("riser-bag", ["info", str(tmp / "nobag")], "no such bag"),
        ("riser-bag", ["export", str(REFERENCE), "--out", str(afile)], "is a file; give a directory"),
        ("riser-bag", ["export", str(REFERENCE), "--out", "/proc/riser/x"], "cannot write there"),
        ("riser-bag", ["recover", str(afile)], "is not a bag"),
        ("riser-bag", ["record", "/proc/riser/bag"], "its folder /proc/riser: cannot write there"),
        ("riser-bag", ["record", str(afile / "bag")], "its folder"),
        ("riser-bag", ["play", str(REFERENCE), "--rate", "-1"], "rate must be > 0"),
        ("riser-bag", ["play", str(REFERENCE), "--start-offset", "99"], "start offset 99 s is outside the bag"),
        ("riser-hil", ["--duration", "1", "--out", str(afile)], "is a file; give a directory"),
        ("riser-hil", ["--duration", "1", *out, "--faults", str(bad_yaml)], "not valid YAML"),
        ("riser-hil", ["--duration", "1", *out, "--record", "/proc/riser/bag"], "--record /proc/riser/bag: its folder"),
        ("riser-hil", ["--duration", "1", *out, "--record", str(REFERENCE)], "exists already"),
    ]


def main_of(prog: str):
    if prog == "riser-sim":
        from riser_core.cli.main import main
    elif prog == "riser-bag":
        from riser_plant.bagtools.cli import main
    else:
        from riser_plant.bringup.hil import main
    return main


def test_every_cli_answers_bad_input_with_one_line_and_exit_2(tmp_path, capsys):
    failures = []
    for prog, argv, needle in cases(tmp_path):
        try:
            status = main_of(prog)(argv)
        except SystemExit as exc:  # argparse
            status = exc.code
        err = capsys.readouterr().err.strip()
        if not (status == 2 and needle in err and len(err.splitlines()) == 1 and err.startswith(prog)):
            failures.append((prog, argv, status, err))
    assert not failures, "\n".join(map(str, failures))
    assert not (tmp_path / "o").exists()  # no output folder made by a run that was refused


ROS_CASES = [  # the ROS entry points, as real processes: (command, what the one line must say)
    ([str(VENV_BIN / "riser-twin"), "--ros-args", "--params-file", "/nonexistent/params.yaml"],
     "riser-twin: error: --params-file /nonexistent/params.yaml: cannot read it"),
    ([sys.executable, "-m", "riser_plant.drivers.backlash_actuator", "--ros-args", "-p", "faults.file:=/nonexistent/f.yaml"],
     "cannot read faults file /nonexistent/f.yaml"),
]


@pytest.mark.parametrize("cmd, needle", ROS_CASES, ids=["riser-twin", "backlash_actuator"])
def test_every_ros_entry_point_answers_bad_input_with_one_line_and_exit_2(tmp_path, cmd, needle):
    res = subprocess.run(cmd, env=ros_env(153, tmp_path), capture_output=True, text=True, timeout=120)
    lines = (res.stdout + res.stderr).strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and needle in lines[0], lines


# ---- property-based: parameters ----
DEFAULTS = default_params()
VALUES = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=20),
                   st.lists(st.one_of(st.floats(), st.text(max_size=5), st.integers()), max_size=4),
                   st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))


@settings(max_examples=120, deadline=None)
@given(st.dictionaries(st.one_of(st.sampled_from(sorted(DEFAULTS)), st.text(max_size=15)), VALUES, max_size=4))
def test_merge_of_random_values_is_a_config_error_or_a_typed_result(updates):
    try:
        out = merge(DEFAULTS, updates, "test")
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    for key in updates:  # what was accepted has the default's type
        assert type(out[key]) is type(DEFAULTS[key]) or (isinstance(DEFAULTS[key], float) and type(out[key]) is float)


@settings(max_examples=120, deadline=None)
@given(st.lists(st.one_of(st.text(max_size=30),
                          st.builds(lambda k, v: f"{k}={v}", st.sampled_from(sorted(DEFAULTS)),
                                    st.text(alphabet=string.printable, max_size=12))), max_size=3))
def test_random_set_items_are_a_config_error_or_accepted(items):
    try:
        merge(DEFAULTS, parse_set(items), "--set")
    except ConfigError as exc:
        assert "\n" not in str(exc)


YAMLISH = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=12),
                                 st.sampled_from(["displacement", "slope", "shear", "thruster", "off", "stuck", "bias",
                                                  "delay", "noise", "loss", "intermittent", "start", "end"])),
                       lambda inner: st.one_of(st.lists(inner, max_size=3),
                                               st.dictionaries(st.sampled_from(["target", "type", "start", "end", "value",
                                                                                "samples", "faults", "seed", "std"]),
                                                               inner, max_size=5)), max_leaves=12)


@settings(max_examples=120, deadline=None)
@given(YAMLISH)
def test_random_faults_files_are_a_fault_error_or_a_schedule(doc):
    try:
        seed, faults = parse(doc, "f.yaml")
    except FaultError as exc:
        assert "\n" not in str(exc)
        return
    assert all(f["start"] >= 0 for f in faults)


# ---- property-based: the bag reader ----
def small_bag(folder: Path) -> Path:
    """A bag of 60 WrenchStamped and 20 JointState messages in several zstd chunks, with metadata.yaml."""
    ts = rosbag2.typestore()
    Wrench, Header, Time = (ts.types[n] for n in ("geometry_msgs/msg/WrenchStamped", "std_msgs/msg/Header",
                                                   "builtin_interfaces/msg/Time"))
    Vector3, Wr = ts.types["geometry_msgs/msg/Vector3"], ts.types["geometry_msgs/msg/Wrench"]
    Joint = ts.types["sensor_msgs/msg/JointState"]
    import numpy as np

    w = rosbag2.BagWriter(folder)
    qos = [rosbag2.qos_profile("keep_last", 10, "reliable", "volatile")]
    a = w.add_topic("/riser/command", "geometry_msgs/msg/WrenchStamped", qos)
    b = w.add_topic("/riser/plant/state", "sensor_msgs/msg/JointState", qos)
    for k in range(60):
        h = Header(stamp=Time(sec=0, nanosec=k * 1000), frame_id="vessel")
        msg = Wrench(header=h, wrench=Wr(force=Vector3(x=float(k), y=0.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0)))
        w.write(a, 1_000_000 + k, bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped")))
        if k % 3 == 0:
            js = Joint(header=h, name=["p_tip", "tau"], position=np.array([0.1 * k, 2.0]), velocity=np.array([]),
                       effort=np.array([]))
            w.write(b, 1_000_000 + k, bytes(ts.serialize_cdr(js, "sensor_msgs/msg/JointState")))
        if k % 10 == 9:
            w.flush()
    w.close()
    return folder


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    return small_bag(tmp_path_factory.mktemp("bag") / "b")


def read_all(folder: Path) -> None:
    """Everything a user can ask of a bag: open, info, every message decoded."""
    bag = rosbag2.open_bag(folder)
    rosbag2.info_text(bag)
    for topic in bag.topics:
        for _ in bag.decoded(topic):
            pass


def reads_or_bag_error(folder: Path) -> None:
    try:
        read_all(folder)
    except rosbag2.BagError as exc:
        assert "\n" not in str(exc)


def mutated(pristine: Path, mcap: bytes | None = None, meta: str | None = None) -> tempfile.TemporaryDirectory:
    tmp = tempfile.TemporaryDirectory()
    folder = Path(tmp.name) / "b"
    shutil.copytree(pristine, folder)
    if mcap is not None:
        (folder / "b_0.mcap").write_bytes(mcap)
    if meta is not None:
        (folder / "metadata.yaml").write_text(meta)
    return tmp


SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@SETTINGS
@given(st.data())
def test_truncated_or_corrupted_mcap_files_only_give_bag_errors(pristine, data):
    raw = (pristine / "b_0.mcap").read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    body = bytearray(raw[:cut])
    for _ in range(data.draw(st.integers(0, 4))):  # a few corrupted bytes
        if body:
            body[data.draw(st.integers(0, len(body) - 1))] = data.draw(st.integers(0, 255))
    with mutated(pristine, bytes(body)) as tmp:
        reads_or_bag_error(Path(tmp) / "b")


@SETTINGS
@given(st.binary(max_size=400), st.booleans())
def test_random_bytes_as_mcap_only_give_bag_errors(pristine, blob, magic):
    with mutated(pristine, (b"\x89MCAP0\r\n" if magic else b"") + blob) as tmp:
        reads_or_bag_error(Path(tmp) / "b")


@SETTINGS
@given(st.one_of(st.text(max_size=200), st.builds(yaml.safe_dump, YAMLISH),
                 st.builds(lambda d: yaml.safe_dump({"rosbag2_bagfile_information": d}), YAMLISH)))
def test_random_metadata_yaml_only_gives_bag_errors(pristine, text):
    with mutated(pristine, meta=text) as tmp:
        reads_or_bag_error(Path(tmp) / "b")


def test_the_bag_reader_reads_the_pristine_bag(pristine):
    """The fixture the properties corrupt is itself a complete, readable bag (else they would test nothing)."""
    bag = rosbag2.open_bag(pristine)
    assert bag.complete and bag.topics["/riser/command"].count == 60 and bag.topics["/riser/plant/state"].count == 20
    assert [m.wrench.force.x for _, m in bag.decoded("/riser/command")] == [float(k) for k in range(60)]
    assert isinstance(io.StringIO(rosbag2.info_text(bag)).read(), str)


def test_riser_errors_are_one_documented_type():
    assert issubclass(rosbag2.BagError, RiserError) and issubclass(FaultError, ConfigError)


def test_riser_hil_monitor_ignores_metrics_that_are_not_the_plants_and_warns_once(tmp_path):
    """A message on /riser/plant/metrics without the plant's fields (another publisher in the run's ROS domain)
    is warned about once and never taken: before, riser-hil's monitor took it and its done-check died with
    KeyError 'done'; the plant's own metrics are still taken after it."""
    from bag_helpers import ros_node
    from rosutil import new_domain
    from riser_msgs_py import convert as cv
    from riser_msgs_py.monitoring import METRIC_FIELDS
    from riser_plant.bringup.monitor import Monitor

    warnings: list[str] = []
    with ros_node(new_domain(), tmp_path, name="monitor_probe") as (node, _):
        mon = Monitor(node)
        node.get_logger().warn = warnings.append  # the monitor's warnings, as it logs them
        for ns in (1_000_000, 2_000_000):
            mon.on_metrics(cv.joint_state(("t",), (ns / 1e9,), ns))
        assert mon.rows.metrics is None and not mon.done and mon.foreign_metrics == 2
        assert len(warnings) == 1 and "done" in warnings[0] and "not the plant's" in warnings[0], warnings
        values = [0.5 if f == "t" else 1.0 for f in METRIC_FIELDS]
        mon.on_metrics(cv.joint_state(METRIC_FIELDS, values, 500_000_000))
        assert mon.rows.metrics is not None and mon.rows.metrics["t"] == 0.5 and mon.rows.metrics["done"] == 1.0
