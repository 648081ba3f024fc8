"""Glue shared by the nodes: executor choice, parameters from the single paper.yaml, clean main()."""
from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import NoReturn
from collections.abc import Callable, Iterator

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from riser_msgs_py.dds_profile import use_project_profile

# Set by SIGINT/SIGTERM. rclpy's own handler shuts the context down inside the signal, that is between any two
# bytecodes of whatever callback is running, which then fails on a dead context ("publisher's context is
# invalid"). Ours only asks the node's loop to stop: the loop returns, the node is destroyed (its timers and
# subscriptions with it), and only then is the context shut down.
_stop = threading.Event()


def _on_stop_signal(signum, frame) -> None:
    # Ctrl-C twice (a loop that does not return): interrupt whatever runs. SIGTERM only ever asks: it can come
    # several times at once (the kernel's parent-death signal is sent once per thread of the process; a
    # supervisor's SIGKILL is the answer to a node that does not stop).
    if _stop.is_set() and signum == signal.SIGINT:
        raise KeyboardInterrupt
    _stop.set()


def install_stop_handlers() -> None:
    """SIGINT and SIGTERM ask the running loop to stop (see `running`) instead of shutting rclpy down."""
    _stop.clear()
    signal.signal(signal.SIGINT, _on_stop_signal)
    signal.signal(signal.SIGTERM, _on_stop_signal)


def running() -> bool:
    """False once SIGINT/SIGTERM arrived or rclpy was shut down: the condition of every node's spin loop."""
    return not _stop.is_set() and rclpy.ok()


def request_stop() -> None:
    """Ask the running loop to stop, as a signal does (a node ending its own run)."""
    _stop.set()


def make_executor():
    """rclpy.experimental.EventsExecutor where it works (about a quarter of the CPU), else single-threaded.

    RISER_EXECUTOR=single forces the SingleThreadedExecutor (for comparisons)."""
    import os

    if os.environ.get("RISER_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor()
        except Exception:  # pragma: no cover - depends on the rclpy build
            pass
    return SingleThreadedExecutor()


def ros_descriptor(key: str, tunable: bool = False):
    """The ROS ParameterDescriptor of parameter `key` from riser_core's descriptor table: its type, description
    (meaning, SI unit, the nodes that read it), allowed values (additional_constraints, and a range where the rule
    is a closed interval), read-only unless `tunable` (the key may change on this running node)."""
    import math

    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
    from riser_core.tables.descriptors import descriptor

    d = descriptor(key)
    kinds = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
             "bool": ParameterType.PARAMETER_BOOL, "str": ParameterType.PARAMETER_STRING,
             "float[]": ParameterType.PARAMETER_DOUBLE_ARRAY}
    unit = f" [{d.unit}]" if d.unit not in ("", "1") else ""
    when = "may be changed on the running controller (applied at the next sample)" if tunable else "read at start"
    out = ParameterDescriptor(name=key, type=kinds[d.type], read_only=not tunable,
                              description=f"{d.description}{unit}; read by {', '.join(d.nodes)}; {when}",
                              additional_constraints=f"allowed: {d.allowed()}")
    lo, hi, lo_in, hi_in = d.bounds
    if lo_in and hi_in and (math.isfinite(lo) or math.isfinite(hi)):  # a closed interval ROS can state
        if d.type == "float":
            out.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
        elif d.type == "int":
            top = 2 ** 63 - 1
            out.integer_range = [IntegerRange(from_value=int(max(lo, -top)), to_value=int(min(hi, top)), step=0)]
    return out


def declare_flat_params(node: Node, defaults: dict, source: str = "parameters", tunable: tuple[str, ...] = ()) -> dict:
    """Declare every dotted parameter (e.g. `riser.EI`) with its descriptor (`ros_descriptor`) and return the
    values, checked by riser_core.params.merge (a wrong key, type or value is a ConfigError naming it and what
    is allowed). Keys in `tunable` may change while the node runs; every other key is read-only.

    A parameter file may write 1 for 1.0: the values given to the node (rcl's overrides) are checked and
    converted to the key's type before they are declared, so the declared type is always the table's.
    """
    from rclpy.parameter import Parameter
    from riser_core.params import merge

    overrides = node._parameter_overrides  # rclpy keeps the --params-file / -p values here until declared
    given = {k: (list(p.value) if isinstance(p.value, (list, tuple)) or hasattr(p.value, "typecode") else p.value)
             for k, p in overrides.items() if k in defaults}
    values = merge(defaults, given, source)
    for key in given:
        overrides[key] = Parameter(key, value=values[key])
    for key, value in values.items():
        if isinstance(value, list) and not value:
            continue  # ROS cannot type an empty list; the default stays
        node.declare_parameter(key, value, ros_descriptor(key, key in tunable))
    return values


def load_params(node: Node, source: str, tunable: tuple[str, ...] = ()) -> dict:
    """Declare every parameter of the single paper.yaml on `node` and return them merged and type-checked.

    Raises riser_core's ConfigError naming a wrong key, type or value (use inside `startup`)."""
    from riser_core.params import default_params

    return declare_flat_params(node, default_params(), source, tunable)


def fatal(node: Node, message: str) -> NoReturn:
    """Log a fatal start-up error as one line and end the node with exit status 2 (bad input)."""
    node.get_logger().fatal(message)
    raise SystemExit(2)


@contextmanager
def startup(node: Node) -> Iterator[None]:
    """Set-up code of a node: a riser_core error (bad parameter, unstable grid ...) or an unusable command key
    file becomes `fatal`."""
    from riser_core.errors import RiserError

    from riser_msgs_py.command_auth import KeyFileError

    try:
        yield
    except (RiserError, KeyFileError) as exc:
        fatal(node, str(exc))


def warm_up(*objects) -> None:
    """Load the compiled kernels of these core objects now (numba reads its cache on first call, ~0.1 s
    each), so that the first sample does not pay for it."""
    for obj in objects:
        obj.warm_up()


def refuse_runtime_changes(node: Node) -> None:
    """Parameters are read once, at start (the model is built from them): refuse later changes with a reason.

    Every parameter of such a node is declared read-only already (rcl refuses a change with "read-only"); this
    also covers parameters a node declares outside the table."""
    from rcl_interfaces.msg import SetParametersResult

    def check(params):
        names = ", ".join(p.name for p in params)
        return SetParametersResult(successful=False, reason=f"{names}: parameters are read at start only; "
                                   "restart the node with the new value (--ros-args -p or a parameter file)")

    node.add_on_set_parameters_callback(check)


def spin_until_shutdown(node: Node) -> None:
    """Spin one node until rclpy shuts down."""
    executor = make_executor()
    executor.add_node(node)
    # EventsExecutor.spin() (rclpy 7.1.6) busy-waits and ignores shutdown; spin_once does neither
    try:
        while running():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()


def settle_garbage() -> None:
    """After set-up: collect once and freeze what survived, so that the cyclic garbage collector no longer
    walks the long-lived objects (modules, numba dispatchers, node state). A full collection then costs
    microseconds instead of milliseconds, which would otherwise be stalls of the control loop."""
    import gc

    gc.collect()
    gc.freeze()


def _params_file_problem(args: list) -> str:
    """Why a `--params-file FILE` of these arguments cannot be used ("" if each is a YAML mapping): checked before
    rcl reads it, which would log its own error line and raise, or accept a file that is not a parameter file."""
    import yaml
    from riser_core.yamlio import safe_load

    for flag, value in zip(args, args[1:]):
        if flag != "--params-file":
            continue
        try:
            with open(value) as fh:
                doc = safe_load(fh)
        except (OSError, UnicodeDecodeError) as exc:
            return f"--params-file {value}: cannot read it ({getattr(exc, 'strerror', None) or exc})"
        except yaml.YAMLError as exc:
            return f"--params-file {value}: not valid YAML ({str(exc).splitlines()[0]})"
        if not isinstance(doc, dict):
            return f"--params-file {value}: not a ROS 2 parameter file (expected a mapping of node names to ros__parameters)"
    return ""


def init_or_exit(args=None, prog: str = "", **init_kwargs) -> None:
    """rclpy.init; ROS arguments rcl cannot use (a missing or malformed --params-file, a bad remap) are one line
    on stderr and exit status 2, not a traceback.

    SIGINT and SIGTERM are this module's (`install_stop_handlers`), not rclpy's, unless the caller passes
    `signal_handler_options`."""
    import os
    import re

    from rclpy._rclpy_pybind11 import RCLError

    name = prog or os.path.basename(sys.argv[0]) or "node"
    problem = _params_file_problem(list(args or []))
    if problem:
        print(f"{name}: error: {problem}", file=sys.stderr)
        raise SystemExit(2)
    ours = "signal_handler_options" not in init_kwargs
    if ours:
        init_kwargs["signal_handler_options"] = SignalHandlerOptions.NO
    use_project_profile()  # quick discovery among many participants (dds_profile.py), unless a profile is set
    try:
        rclpy.init(args=args, **init_kwargs)
    except RCLError as exc:
        reason = re.sub(r",? at /\S+:\d+", "", str(exc)).strip()
        print(f"{name}: error: bad ROS arguments: {reason}", file=sys.stderr)
        raise SystemExit(2) from None
    if ours:
        install_stop_handlers()


def node_cli(argv: list, description: str = "") -> list:
    """The command-line conventions of the project's tools for a node's console script (riser-plant, controller,
    riser-live, ...): what comes before `--ros-args` may be --help, --version or `--params A B` (each one a
    `--params-file` for rcl); the returned argv is what rclpy gets. Nothing before `--ros-args`: `argv` as given."""
    import os

    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    ours, ros = list(argv[1:cut]), list(argv[cut:])
    if not ours and "_ARGCOMPLETE" not in os.environ:  # (a shell asking for completions gets the parser's)
        return list(argv)
    from riser_core.cli.common import ErrorParser, add_params_arg, examples

    prog = os.path.basename(str(argv[0])) or "node"
    parser = ErrorParser(prog=prog, description=description or f"{prog}: a node of the vessel-riser graph (ROS 2).",
                         epilog=examples(f"{prog} --params results/hil/params.yaml",
                                         f"{prog} --params thruster.yaml sensors.yaml --ros-args -r __ns:=/rig1",
                                         f"{prog} --ros-args --params-file results/hil/params.yaml -p hil.mode:=realtime"))
    add_params_arg(parser, "parameter file(s), each passed to rcl as --params-file (later files win); ROS arguments "
                           "follow --ros-args")
    args = parser.parse_args(ours)
    if not args.params:
        return [argv[0], *ros]
    from riser_core.params import resolve_file

    files = [a for f in args.params for a in ("--params-file", str(resolve_file(f)))]
    return [argv[0], *(ros or ["--ros-args"]), *files]


def run_node(factory: Callable[[], Node], args=None, body: Callable[[Node], object] = spin_until_shutdown,
             cli: bool = False, **init_kwargs) -> int:
    """init, build the node, run `body(node)` (default: spin until shutdown), destroy, shutdown.

    `body` loops while `running()`. Ctrl-C, SIGTERM and external shutdown end quietly with status 0; a
    SystemExit (a node ending its run, or refusing its parameters) carries its status; `body` may return a
    status too. The node (timers, subscriptions) is destroyed before the context is shut down.
    `cli`: the project's own executables read --help/--version/--params before --ros-args (`node_cli`); a
    program of its own (a third-party driver or controller using this helper) keeps its arguments to itself.
    """
    argv = list(sys.argv if args is None else args)
    init_or_exit(node_cli(argv) if cli else argv, **init_kwargs)
    node = None
    try:
        node = factory()
        settle_garbage()
        return int(body(node) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
