"""`make bench-msg`: what one message costs the middleware here, the floor under the graph's CPU per sample.

    python bench/msg_cost.py [--seconds 8] [--rates 100 1000] [--qos reliable best_effort]

A control sample of the three-process graph is six messages between processes (three sensor topics, the
command, the thrust, /clock to the actuator's use_sim_time), each published once and taken once. This bench
measures one such hop alone, the way the nodes make it: a publisher process writes a WrenchStamped as CDR bytes
(`riser_msgs_py.wire`, no rclpy conversion) at a fixed rate, a subscriber process takes it raw through an
EventsExecutor spin_once loop (riser_msgs_py.node_utils), both with the project's Fast DDS profile
(shared-memory transport) and the contract's QoS (reliable, keep last 1000) or best effort for comparison.

Per message it prints the CPU (user + sys, /proc/<pid>/task/*/stat) of each side, split by thread: the Python
thread (publish, or take + callback), the shared-memory receive thread (`dds.shm.*`: woken per message), the
event thread (`dds.ev.*`: heartbeats and acknowledgements of reliable writers) and the rest, minus what the
same two processes spend in the same time without messages (discovery announcements, timers). And what a
bare wake-up from a sleep costs this machine (alone, and waking a second thread through a condition variable:
a receiver's middleware thread, then its executor's), and what an idle `spin_once(timeout_sec=0)` costs (CPU
and wall: it sleeps the thread's timer slack, 50 us by default, then returns). Prints figures; asserts
nothing. Traffic stays on loopback.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLK_TCK = os.sysconf("SC_CLK_TCK")
TOPIC = "/bench/msg_cost"
GROUPS = ("python", "dds.shm", "dds.ev", "other")


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds (user + sys) of each thread group of process pid."""
    out = dict.fromkeys(GROUPS, 0.0)
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as fh:
                comm = fh.read().strip()
            with open(f"/proc/{pid}/task/{tid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:  # a thread that ended meanwhile
            continue
        group = "python" if tid == str(pid) else next((g for g in GROUPS[1:3] if comm.startswith(g)), "other")
        out[group] += (int(fields[11]) + int(fields[12])) / CLK_TCK
    return out


def qos(name: str):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability = ReliabilityPolicy.RELIABLE if name == "reliable" else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=reliability)


def role_publisher(rate: float, qos_name: str, ready: Path, go: Path, count: int) -> None:
    """Publish `count` messages at `rate` Hz once `go` exists (0: none), then wait to be ended."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    from riser_msgs_py import convert as cv
    from riser_msgs_py import wire

    rclpy.init()
    node = rclpy.create_node("msg_cost_pub")
    pub = wire.fast_publisher(node.create_publisher(WrenchStamped, TOPIC, qos(qos_name)))
    while node.count_subscribers(TOPIC) == 0:
        time.sleep(0.01)
    ready.touch()
    while not go.exists():
        time.sleep(0.01)
    msg = cv.wrench_msg(1.0, 0)
    t0 = time.monotonic()
    for k in range(count):
        delay = t0 + k / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        pub.publish(cv.set_wrench(msg, float(k), k + 1))
    while True:
        time.sleep(1.0)


def role_subscriber(qos_name: str, ready: Path) -> None:
    """Take every message raw through an EventsExecutor spin_once loop, as the nodes do; count them in `ready`."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    from riser_msgs_py.node_utils import make_executor

    rclpy.init()
    node = rclpy.create_node("msg_cost_sub")
    got = [0]
    node.create_subscription(WrenchStamped, TOPIC, lambda data: got.__setitem__(0, got[0] + 1), qos(qos_name),
                             raw=True)
    executor = make_executor()
    executor.add_node(node)
    ready.touch()
    last = time.monotonic()
    while True:
        executor.spin_once(timeout_sec=0.1)
        if time.monotonic() - last > 0.2:
            ready.write_text(str(got[0]))
            last = time.monotonic()


def env_for(domain: int, tmp: Path) -> dict:
    from riser_msgs_py.dds_profile import use_project_profile

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "roslog"))
    use_project_profile(env)
    return env


def wait_for(path: Path, what: str, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > end:
            raise SystemExit(f"msg_cost: {what} did not get ready within {timeout:g} s")
        time.sleep(0.02)


def measure(rate: float, qos_name: str, seconds: float, domain: int, tmp: Path) -> dict[str, dict[str, float]]:
    """CPU seconds per thread group of publisher and subscriber over `seconds` of `rate` Hz (0: idle)."""
    run = tmp / f"r{rate:g}_{qos_name}_{time.monotonic_ns()}"
    run.mkdir()
    env = env_for(domain, tmp)
    me = [sys.executable, __file__]
    count = int(rate * (seconds + 4.0))
    sub = subprocess.Popen(me + ["--role", "sub", "--qos", qos_name, "--ready", str(run / "sub")], env=env)
    pub = None
    try:
        wait_for(run / "sub", "the subscriber")
        pub = subprocess.Popen(me + ["--role", "pub", "--qos", qos_name, "--rate", f"{max(rate, 1.0)}",
                                     "--count", str(count if rate else 0), "--ready", str(run / "pub"),
                                     "--go", str(run / "go")], env=env)
        wait_for(run / "pub", "the publisher")
        time.sleep(1.0)  # discovery settled
        (run / "go").touch()
        time.sleep(1.0)  # the first messages (histories filling) are not measured
        a = {"pub": thread_cpu(pub.pid), "sub": thread_cpu(sub.pid)}
        time.sleep(seconds)
        b = {"pub": thread_cpu(pub.pid), "sub": thread_cpu(sub.pid)}
        time.sleep(0.5)  # the subscriber writes its count every 0.2 s
        received = int((run / "sub").read_text() or 0)
        if received < 0.9 * rate * (1.0 + seconds):  # what went out until the second snapshot
            raise SystemExit(f"msg_cost: the subscriber took {received} messages, fewer than were sent "
                             f"({rate:g} Hz, {qos_name}): the figures would not be per message")
        return {side: {g: b[side][g] - a[side][g] for g in GROUPS} for side in a}
    finally:
        for proc in (pub, sub):
            if proc is not None:
                proc.kill()
                proc.wait()


def idle_spin_cost(domain: int, tmp: Path) -> str:
    """CPU and wall time of an idle EventsExecutor spin_once(0), with the default and a 1 ns timer slack."""
    code = """
import ctypes, time, rclpy
from riser_msgs_py.node_utils import make_executor
rclpy.init(); node = rclpy.create_node("msg_cost_idle"); ex = make_executor(); ex.add_node(node)
for slack in (None, 1):
    if slack: ctypes.CDLL(None).prctl(29, slack, 0, 0, 0)  # PR_SET_TIMERSLACK
    for _ in range(200): ex.spin_once(timeout_sec=0.0)
    n = 2000; w0 = time.perf_counter(); c0 = time.thread_time()
    for _ in range(n): ex.spin_once(timeout_sec=0.0)
    print(f"{'default' if slack is None else '1 ns'}: {1e6 * (time.thread_time() - c0) / n:.1f} us CPU, "
          f"{1e6 * (time.perf_counter() - w0) / n:.1f} us wall")
"""
    res = subprocess.run([sys.executable, "-c", code], env=env_for(domain, tmp), capture_output=True, text=True,
                         timeout=120)
    return res.stdout.strip().replace("\n", "; ") or res.stderr.strip().splitlines()[-1]


def wakeup_cost(seconds: float = 3.0) -> str:
    """CPU of one wake-up of this process from a sleep at 100 Hz and 1 kHz, alone and with a condition-variable
    notify of a second thread (what a message costs a receiver at least: its middleware thread, then its executor)."""
    import threading

    out = []
    for rate in (100.0, 1000.0):
        n = int(seconds * rate)
        c0, t0 = time.process_time(), time.monotonic()
        for k in range(n):
            delay = t0 + (k + 1) / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        alone = (time.process_time() - c0) / n
        cond, count = threading.Condition(), [0]

        def waiter(cond: threading.Condition, count: list[int], n: int) -> None:
            with cond:
                while count[0] < n:
                    cond.wait()

        thread = threading.Thread(target=waiter, args=(cond, count, n))
        thread.start()
        c0, t0 = time.process_time(), time.monotonic()
        for k in range(n):
            delay = t0 + (k + 1) / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            with cond:
                count[0] += 1
                cond.notify()
        thread.join()
        both = (time.process_time() - c0) / n
        out.append(f"{rate:g} Hz: {1e6 * alone:.0f} us alone, {1e6 * both:.0f} us with a second thread woken")
    return "; ".join(out)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=8.0, help="measured seconds per case")
    p.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0], help="messages per second")
    p.add_argument("--qos", nargs="+", default=["reliable", "best_effort"], choices=["reliable", "best_effort"])
    p.add_argument("--role", choices=["pub", "sub"], help=argparse.SUPPRESS)
    p.add_argument("--rate", type=float, default=0.0, help=argparse.SUPPRESS)
    p.add_argument("--count", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--ready", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--go", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.role == "pub":
        role_publisher(args.rate, args.qos[0], args.ready, args.go, args.count)
        return 0
    if args.role == "sub":
        role_subscriber(args.qos[0], args.ready)
        return 0
    domain = int(os.environ.get("RISER_BENCH_DOMAIN", "158"))
    print(f"# msg_cost: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
          f"CPU per message [us] = (CPU with messages - CPU idle) / messages, {args.seconds:g} s per case")
    with tempfile.TemporaryDirectory(prefix="msg_cost_") as tmp_name:
        tmp = Path(tmp_name)
        print(f"a wake-up from sleep (CPU per wake-up): {wakeup_cost()}")
        print(f"idle spin_once(0): {idle_spin_cost(domain, tmp)}")
        print("| QoS | rate Hz | publisher: python | pub dds.shm | pub dds.ev | pub other | subscriber: python | "
              "sub dds.shm | sub dds.ev | sub other | total us per message |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for qos_name in args.qos:
            idle = measure(0.0, qos_name, args.seconds, domain, tmp)
            for rate in args.rates:
                busy = measure(rate, qos_name, args.seconds, domain, tmp)
                n = rate * args.seconds
                cells = [1e6 * (busy[side][g] - idle[side][g]) / n for side in ("pub", "sub") for g in GROUPS]
                print(f"| {qos_name} | {rate:g} | " + " | ".join(f"{c:.0f}" for c in cells) +
                      f" | **{sum(cells):.0f}** |", flush=True)
        print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
