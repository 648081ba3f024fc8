"""The node classes built in this process (no spawning): their logic against the core, and start-up errors."""
from __future__ import annotations

import subprocess
import sys

import pytest
import rclpy
from rclpy.parameter import Parameter

from helpers import params_with
from rosutil import ros_env, wait_for
from riser_core.plant.actuator import Actuator
from riser_core.control.controllers import Controller


@pytest.fixture
def context(tmp_path, monkeypatch):
    env = ros_env(tmp_path)
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, env[key])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    yield ctx
    rclpy.shutdown(context=ctx)


def _overrides(**values) -> list[Parameter]:
    return [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]


def test_controller_node_completes_samples_by_stamp_and_answers_resent_ones(context):
    from builtin_interfaces.msg import Time

    from riser_controller.controller_node import ControllerNode

    node = ControllerNode("controller_under_test", context=context, parameter_overrides=_overrides(
        control__controller="he2011", control__period=0.002))
    try:
        ref = Controller("he2011", params_with(), 0.002)
        samples = [(0, (1.0, 1e-3, -2e-6)), (2_000_000, (1.1, 1.2e-3, -1e-6)), (4_000_000, (1.3, 0.9e-3, 3e-6))]
        for ns, values in samples:
            stamp = Time(sec=0, nanosec=ns)
            for index in (2, 0, 1):  # any arrival order; the sample is complete after the third
                node.on_signal(stamp, index, values[index])
            assert node.last_ns == ns and node.last_command == ref.update(*values)
        before = node.last_command
        node.on_signal(Time(sec=0, nanosec=2_000_000), 0, 9.0)  # a re-sent old sample: no recomputation
        node.on_signal(Time(sec=0, nanosec=2_000_000), 1, 9.0)
        node.on_signal(Time(sec=0, nanosec=2_000_000), 2, 9.0)
        assert node.last_ns == 4_000_000 and node.last_command == before
        assert node.controller.snapshot() == ref.snapshot()
    finally:
        node.destroy_node()


def test_actuator_node_applies_the_core_backlash_and_resets_on_stop(context, tmp_path):
    from geometry_msgs.msg import WrenchStamped

    from riser_msgs_py import command_auth
    from riser_msgs_py import convert as cv
    from riser_plant.drivers.backlash_actuator import BacklashActuatorNode

    key = command_auth.create_key_file(tmp_path / "command.key")
    node = BacklashActuatorNode("actuator_under_test", context=context,
                                parameter_overrides=_overrides(backlash__B=1.0e6, hil__command_key=str(key)))
    signer = command_auth.Signer(command_auth.load_key(key), "controller")

    def command(gamma: float, ns: int) -> WrenchStamped:
        return signer.sign(cv.wrench_msg(gamma, ns))  # the run's key (riser_msgs_py.command_auth)

    try:
        assert node.active
        ref = Actuator(1.0, 1.0e6)
        for i, gamma in enumerate((2.0e6, 3.5e6, 3.0e6, -1.0e6)):
            node._on_command(command(gamma, (i + 1) * 1000))  # the framework's callback, as DDS would call it
            assert node.thrust_in_force == ref.update(gamma)
        node._on_command(cv.wrench_msg(-9.0e6, 5000))  # unsigned: refused, whatever it claims
        assert node.commands_applied == 4 and node.health.counters["commands_unauthenticated"] == 1
        node._on_command(command(9.0e6, 2000))  # stale stamp: answered with the last thrust, not applied
        assert node.thrust_in_force == ref.snapshot()["play"] and node.commands_applied == 4
        node.trigger_deactivate()  # an inactive driver does not leave the thruster running
        assert not node.active and node.thrust_in_force == 0.0
        assert node.actuator.snapshot() == {"play": 0.0, "tau": 0.0}
    finally:
        node.destroy_node()


def test_realtime_plant_ignores_a_thrust_stamped_beyond_the_thrust_timeout(context):
    """A thrust held up in the middleware or the executor (seen on a loaded machine: the report of t = 0.29 s
    arriving at t = 3.08 s) is not the thruster's present output: it is neither applied nor a sign of life."""
    from riser_msgs_py import convert as cv
    from riser_plant.plant_node import PlantNode

    node = PlantNode("plant_under_test", context=context, parameter_overrides=_overrides(
        hil__mode="realtime", hil__thrust_timeout=1.0, control__period=0.01))
    try:
        node.started = node.pacing = True
        node.k = 308  # t = 3.08 s
        node.last_thrust_wall, node.lost_since, node.tau = 0.0, 2.0, 0.0  # lost: zero thrust held
        node.on_thrust(cv.wrench_msg(-2.3e5, 290_000_000))  # 2.79 s behind: stale
        assert node.latest_thrust is None and node.lost_since == 2.0 and node.last_thrust_wall == 0.0
        assert node.diag.counters["stale_thrust"] == 1
        node.on_thrust(cv.wrench_msg(-1.0e5, 2_090_000_000))  # 0.99 s behind: within the timeout, taken
        assert node.latest_thrust == (2_090_000_000, -1.0e5) and node.lost_since is None
        assert node.diag.counters["stale_thrust"] == 1
        node.on_thrust(cv.wrench_msg(0.0, 3_070_000_000))  # the watchdog's zero, stamped by the plant's clock
        assert node.latest_thrust == (3_070_000_000, 0.0)
    finally:
        node.destroy_node()


@pytest.mark.parametrize("clock_period,every", [(0.0, 1), (0.05, 5), (0.037, 4)])
def test_the_plant_publishes_clock_every_clock_period(context, clock_period, every):
    """/clock is what use_sim_time followers (the actuator's watchdog timer) run on: every sample by default,
    every round(hil.clock_period / control.period) samples when set (a 1 kHz rig's followers need far fewer);
    the sensors go every sample either way."""
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_plant.plant_node import PlantNode

    node = PlantNode("plant_under_test", context=context, parameter_overrides=_overrides(
        hil__mode="lockstep", control__period=0.01, hil__clock_period=clock_period))
    probe = rclpy.create_node("clock_probe", context=context)
    clocks: list[int] = []
    probe.create_subscription(Clock, c.CLOCK, lambda m: clocks.append(cv.stamp_ns(m.clock)), c.QOS_CLOCK)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    def spin() -> None:
        executor.spin_once(timeout_sec=0.05)

    try:
        assert wait_for(lambda: node.pub_clock.get_subscription_count() > 0, 20.0, spin), \
            "the probe's /clock subscription never matched the plant's publisher"
        node.started = True
        for k in range(1, 31):  # the thrust of sample k - 1: the plant steps and publishes sample k
            node.on_thrust(cv.wrench_msg(0.0, node.t_ns))
            assert node.k == k
            if k % every == 0:
                assert wait_for(lambda: bool(clocks) and clocks[-1] == node.t_ns, 10.0, spin), \
                    f"no /clock for sample {k}: got {clocks}"
        executor.spin_once(timeout_sec=0.2)  # anything published after the last expected one
        assert clocks == [k * 10_000_000 for k in range(1, 31) if k % every == 0]
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()


@pytest.mark.parametrize("module,args,needle", [
    ("riser_plant.drivers.backlash_actuator", ["-p", "backlash.B:=-1.0"], "backlash: varrho must be > 0 and B >= 0"),
    ("riser_plant.drivers.backlash_actuator", ["-p", "hil.watchdog_timeout:=0.0"], "hil.watchdog_timeout must be > 0"),
    ("riser_controller.controller_node", ["-p", "control.controller:=pid"], "control.controller: 'pid' is not allowed; allowed: one of none, "),
    ("riser_controller.controller_node", ["-p", "guard.safe_command:=zero"],
     "guard.safe_command: 'zero' is not allowed; allowed: one of hold, ramp"),
    ("riser_plant.plant_node", ["-p", "grid.dt:=0.5"], "is unstable for N = 20 segments"),
])
def test_a_bad_parameter_is_one_fatal_line_and_exit_2(tmp_path, module, args, needle):
    res = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], env=ros_env(tmp_path),
                         capture_output=True, text=True, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert needle in out and "Traceback" not in out
