# PYTHON_ARGCOMPLETE_OK
"""`riser-bag`: record, inspect, replay, export and recover rosbag2 bags (read through rosbags: MCAP or sqlite3,
split, compressed; written as MCAP).

    riser-bag record BAG [--topics T ... | --all] [--exclude T ...] [--duration S] [--params FILE.yaml ...]
    riser-bag info BAG
    riser-bag play BAG [--rate X] [--loop] [--start-offset S] [--topics T ...] [--exclude T ...]
                       [--clock-from-stamps] [--wait S | --no-wait]
    riser-bag export BAG --out DIR [--force] [--topics T ...] [--no-figures] [--quiet]
    riser-bag recover BAG

`record` and `play` run the `recorder` / `player` node in this process (ROS_DOMAIN_ID etc. from the
environment); `info`, `export` and `recover` need no ROS. Bad input (a missing or corrupt bag, an unknown
topic) is one line on stderr, exit status 2. Design notes (log time, compression, flushing, recovery):
riser_plant.rosbag2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from collections.abc import Sequence

from riser_plant import rosbag2
from riser_plant.bringup.recording import ros_list
from riser_core.cli.common import EXIT_BAD_INPUT, ErrorParser, Progress, add_force_arg, add_params_arg, add_quiet_arg, examples
from riser_core.errors import RiserError


class DeprecatedFlag(argparse.Action):
    """An old spelling of a flag: sets the new one's value and says, on stderr, what to write instead."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs) -> None:
        self.new = new
        super().__init__(option_strings, dest, nargs=0, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"{parser.prog}: warning: {option_string} is deprecated (ros2 bag play --clock means receive time); "
              f"use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, True)


def build_parser() -> argparse.ArgumentParser:
    p = ErrorParser(prog="riser-bag", description="Record, inspect, replay, export and recover rosbag2 (MCAP) bags.",
                    epilog=examples("riser-bag record results/run.bag --params results/hil/params.yaml",
                                    "riser-bag play results/run.bag --clock-from-stamps --rate 2",
                                    "riser-bag export results/run.bag --out results/run_csv"))
    sub = p.add_subparsers(dest="command", required=True, parser_class=ErrorParser)
    rec = sub.add_parser("record", help="record topics of the graph (default: the twin's, /clock, /diagnostics and "
                         "/parameter_events)", epilog=examples(
                             "riser-bag record results/run.bag", "riser-bag record results/all.bag --all --exclude /rosout",
                             "riser-bag record results/cmd.bag --topics /riser/command /riser/thrust --duration 60"))
    rec.add_argument("bag", type=Path, help="bag folder to create")
    rec.add_argument("--duration", type=float, default=0.0, help="stop after S wall seconds (0: at Ctrl-C)")
    add_params_arg(rec, "parameter file(s) of the run (merged in order on the defaults), stored in the bag")
    rec.add_argument("--all", action="store_true", help="every topic of the graph, also those that appear later")
    info = sub.add_parser("info", help="topics, types, counts, duration, start and end",
                          epilog=examples("riser-bag info results/run.bag"))
    info.add_argument("bag", type=Path)
    play = sub.add_parser("play", help="publish the recorded messages with their recorded timing", epilog=examples(
        "riser-bag play results/run.bag", "riser-bag play results/run.bag --clock-from-stamps --rate 0.5",
        "riser-bag play results/run.bag --topics /riser/command --start-offset 10 --loop"))
    play.add_argument("bag", type=Path)
    play.add_argument("--rate", type=float, default=1.0, help="speed factor (2: twice as fast)")
    play.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    play.add_argument("--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    play.add_argument("--clock-from-stamps", dest="clock", action="store_true",
                      help="publish /clock from the messages' header stamps (the recorded simulation time) instead of "
                           "the recorded /clock (unlike ros2 bag play --clock, which publishes the receive time)")
    play.add_argument("--clock", dest="clock", action=DeprecatedFlag, new="--clock-from-stamps", default=False,
                      help=argparse.SUPPRESS)
    wait = play.add_mutually_exclusive_group()
    wait.add_argument("--wait", type=float, default=10.0, metavar="S",
                      help="wait up to S s for a subscriber of every played topic")
    wait.add_argument("--no-wait", dest="wait", action="store_const", const=0.0, help="do not wait for subscribers")
    exp = sub.add_parser("export", help="a CSV per topic and the riser-sim figures", epilog=examples(
        "riser-bag export results/run.bag --out results/run_csv",
        "riser-bag export results/run.bag --out results/cmd --topics /riser/command --no-figures --force"))
    exp.add_argument("bag", type=Path)
    exp.add_argument("--out", type=Path, required=True, help="output directory")
    add_force_arg(exp)
    exp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_quiet_arg(exp)
    rcv = sub.add_parser("recover", help="rebuild summary, footer and metadata.yaml of an unclosed bag",
                         epilog=examples("riser-bag recover results/killed.bag"))
    rcv.add_argument("bag", type=Path)
    for sp in (rec, play, exp):
        sp.add_argument("--topics", action="extend", nargs="+", default=[], metavar="T",
                        help="only these topics (record: any topic of the graph, e.g. /rosout)")
        sp.add_argument("--exclude", action="extend", nargs="+", default=[], metavar="T", help="not these topics")
    return p


def cmd_record(args: argparse.Namespace) -> int:
    from riser_plant.bagtools import recorder_node

    if args.bag.exists():
        raise rosbag2.BagError(f"{args.bag} exists already; a bag is never overwritten: choose a new path")
    rosbag2.check_bag_parent(args.bag, "record BAG")
    if args.all and args.topics:
        raise rosbag2.BagError("record: give --topics or --all, not both")
    recorder_node.check_topic_names([*args.topics, *args.exclude])
    for f in args.params:
        if not Path(f).is_file():
            raise rosbag2.BagError(f"--params {f}: no such file")
    params_file = run_params_file(args.params)
    if args.duration < 0:
        raise rosbag2.BagError(f"--duration must be >= 0, got {args.duration:g}")
    ros = ["-p", f"bag:={args.bag}", "-p", f"duration:={float(args.duration)}"]
    if args.topics:
        ros += ["-p", f"topics:={ros_list(args.topics)}"]
    if args.exclude:
        ros += ["-p", f"exclude:={ros_list(args.exclude)}"]
    if args.all:
        ros += ["-p", "all:=true"]
    if params_file is not None:
        ros += ["-p", f"params_file:={params_file}"]
    try:
        return recorder_node.main(["riser-bag", "--ros-args", *ros])
    finally:
        if params_file is not None and len(args.params) > 1:
            params_file.unlink(missing_ok=True)  # the merged file: the bag holds its copy


def run_params_file(files: Sequence[str]) -> Path | None:
    """The parameter file the bag stores: the one given, or several merged in order on the defaults (written to a
    temporary file the recorder copies into the bag); None without --params."""
    if not files:
        return None
    if len(files) == 1:
        return Path(files[0]).resolve()
    import tempfile

    from riser_core.params import load_params, to_ros_yaml

    merged = to_ros_yaml(load_params(list(files)))
    fd, name = tempfile.mkstemp(prefix="riser-bag-params-", suffix=".yaml")
    with open(fd, "w") as fh:
        fh.write(merged)
    return Path(name)


def cmd_play(args: argparse.Namespace) -> int:
    from riser_plant.bagtools import player_node

    player_node.check_play(str(args.bag), args.rate, args.start_offset, args.topics, args.exclude, args.clock)
    ros = ["-p", f"bag:={args.bag}", "-p", f"rate:={float(args.rate)}", "-p", f"loop:={str(args.loop).lower()}",
           "-p", f"start_offset:={float(args.start_offset)}", "-p", f"clock:={str(args.clock).lower()}",
           "-p", f"wait_subscribers:={float(args.wait)}"]
    if args.topics:
        ros += ["-p", f"topics:={ros_list(args.topics)}"]
    if args.exclude:
        ros += ["-p", f"exclude:={ros_list(args.exclude)}"]
    return player_node.main(["riser-bag", "--ros-args", *ros])


def cmd_info(args: argparse.Namespace) -> int:
    print(rosbag2.info_text(rosbag2.open_bag(args.bag)))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """A CSV per topic; for a recorded riser-hil run also its trace.csv, summary.json, field.npz and figures,
    assembled exactly as riser-hil assembles them live (riser_plant.assemble)."""
    from riser_core.runs.outputs import prepare_output_dir
    from riser_msgs_py import contract as c

    from riser_core.cli.common import refuse_existing

    refuse_existing(args.out, args.force)  # nothing exported before is lost
    prepare_output_dir(args.out)  # an unusable --out fails before the bag is read
    bag = rosbag2.open_bag(args.bag)
    topics = rosbag2.select_topics(list(bag.topics), args.topics, args.exclude)
    if bag.problem:
        print(f"riser-bag: warning: {bag.folder}: {bag.problem}; exporting its complete chunks", file=sys.stderr)
    total = sum(bag.topics[t].count for t in topics)
    progress = Progress(total, "messages", rate="messages/s", quiet=args.quiet)
    paths = rosbag2.export_csv(bag, args.out, topics, progress=progress.step)
    progress.close(progress.done)
    if c.PLANT_STATE in bag.topics:
        paths += export_run(bag, args.out, figures=not args.no_figures)
    print(f"wrote {len(paths)} files to {args.out}/: {', '.join(p.name for p in paths)}")
    return 0


def export_run(bag: rosbag2.Bag, out: Path, figures: bool) -> list[Path]:
    """The recorded run as riser-hil's outputs (the bag's own parameter file, if it has one, in summary.json)."""
    from riser_core.runs.outputs import write_outputs
    from riser_core.params import read_yaml

    from riser_plant.assemble import assemble
    from riser_plant.bagtools.recorded_run import profile_positions, run_rows  # rclpy: not for --help

    params = read_yaml(bag.params_file) if bag.params_file else {}
    result = assemble(run_rows(bag), params, profile_positions(bag), wall=float("nan"))
    label = f"bag {bag.folder.name}"
    result.faults = recorded_faults(bag)
    paths = list(write_outputs(result, out, label, {"source_bag": str(bag.folder)}).values())
    if figures:
        from riser_core.runs.figures import run_figures

        paths += run_figures(result, out, label)
    return paths


def recorded_faults(bag: rosbag2.Bag) -> list[dict]:
    """The faults the plant and the actuator reported on /riser/faults: label and the samples applied (latest)."""
    from riser_msgs_py import contract as c

    counts: dict[str, float] = {}
    if c.FAULTS in bag.topics:
        for _, m in bag.decoded(c.FAULTS):
            for name, n in zip(m.name, m.velocity):
                counts[name] = max(counts.get(name, 0.0), float(n))
    def order(name: str) -> int:  # "f<i>: ...", in the faults file's order
        head = name.split(":", 1)[0][1:]
        return int(head) if head.isdigit() else 0

    return [{"label": name, "samples_applied": int(counts[name])} for name in sorted(counts, key=order)]


def cmd_recover(args: argparse.Namespace) -> int:
    bag, done = rosbag2.recover(args.bag)
    print(f"{bag.folder}: {done}; {bag.count} messages, {(bag.end_ns - bag.start_ns) / 1e9:.3f} s")
    return 0


COMMANDS = {"record": cmd_record, "info": cmd_info, "play": cmd_play, "export": cmd_export, "recover": cmd_recover}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (RiserError, OSError) as exc:
        print(f"riser-bag: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
