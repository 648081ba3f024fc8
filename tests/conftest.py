"""Shared fixtures. Helper functions live in support/ (helpers.py, rosutil.py, bag_helpers.py, exact_beam.py ...),
on the import path through pyproject.toml's pytest `pythonpath`."""
from __future__ import annotations

import pytest

from riser_core.params import load_params
from riser_msgs_py.dds_profile import use_project_profile

use_project_profile()  # the tests' own participants (probes) and every process they start discover as the nodes do


# The files that take longest (measured: each 25-70 s of test time on a 2-core machine), started first so that
# under `make test`'s workers the short files fill the end instead of one long file running on alone. Then the
# rest of the ROS tests, then the ROS-free ones (many short tests: the best filling). Only the order changes.
LONGEST_FIRST = ("test_arbitration.py", "test_bags.py", "test_ros_graph.py", "test_registry.py", "test_command_path.py",
                 "test_crash_restart.py", "test_twin.py", "test_param_tuning.py", "test_sensors_ros.py",
                 "test_live.py", "test_cli.py", "test_sweep.py", "test_sensors.py", "test_modbus.py")
FOLDERS = ("graph", "conformance", "core")


def pytest_collection_modifyitems(session, config, items):
    def key(item) -> tuple[int, int]:
        path = item.path
        first = LONGEST_FIRST.index(path.name) if path.name in LONGEST_FIRST else len(LONGEST_FIRST)
        folder = FOLDERS.index(path.parent.name) if path.parent.name in FOLDERS else len(FOLDERS)
        return first, folder

    items.sort(key=key)  # stable: the tests of a file keep their order


@pytest.fixture
def paper_params():
    return load_params()


@pytest.fixture(autouse=True)
def _clean_logs(request):
    """Every test's logs (node logs, riser-hil's logs/, ROS_LOG_DIR) are checked after the test: a Python
    traceback or an exception in a callback fails it, whatever it asserted (rosutil.assert_clean_logs)."""
    from rosutil import assert_clean_logs

    # asked for here, before the test, so that tmp_path is torn down after this check, not before it
    tmp = request.getfixturevalue("tmp_path") if "tmp_path" in request.fixturenames else None
    yield
    if tmp is not None:
        assert_clean_logs(tmp)


def pytest_sessionfinish(session, exitstatus):
    """The logs of module- and session-scoped set-ups (tmp_path_factory) are checked once, at the end."""
    from rosutil import log_problems

    factory = getattr(session.config, "_tmp_path_factory", None)
    if factory is None or hasattr(session.config, "workerinput"):
        return  # an xdist worker: the controller checks the whole base folder
    problems = log_problems(factory.getbasetemp())
    if problems:
        print("\nlogs with a Python traceback or a callback exception:\n  " + "\n  ".join(problems[:40]))
        session.exitstatus = 1
