"""The project's Fast DDS profile: discovery that stays quick when a graph has many participants.

With `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (every test and riser-hil's own advice) the middleware announces a
participant only to the localhost ports of participant ids 0-3, and again every 3 s. A riser-hil graph has more
participants than that (launcher, plant, actuator, controller, recorder, live view, a test's probe), and they
start at the same moment: measured on a 2-core machine, an old participant and three newcomers started
together (five trials, 15 newcomers): with Fast DDS's defaults 2 matched only after 1.7-1.8 s and 5 not within
10 s; with 32 peer ports alone 5 still took 1.7-2.3 s; with this profile (32 peer ports, an announcement every
0.25 s) all 15 matched within 0.14 s.

`use_project_profile()` points Fast DDS at `fastdds_profile.xml` before the first participant is created, unless
the environment already names a profile (FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE: a
site's own profile wins) or another middleware is chosen (RMW_IMPLEMENTATION). The processes a node starts
inherit it. Participants without it (a user's own tools) still discover the graph, at Fast DDS's default pace.
"""
from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILE = Path(__file__).with_name("fastdds_profile.xml")
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
FAST_DDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def use_project_profile(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Name the project's profile in `environ` (default: this process's environment, which children inherit)
    unless a profile is already named or the middleware is not Fast DDS; returns whether it did."""
    if any(environ.get(v) for v in PROFILE_VARIABLES):
        return False
    if environ.get("RMW_IMPLEMENTATION", "") not in FAST_DDS_RMWS:
        return False
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    return True
