"""The project's Fast DDS profile (riser_msgs_py.dds_profile): named only where no profile and no other middleware
is chosen, installed with the package, and saying what its docstring says (32 peer ports, 0.25 s announcements,
writers heartbeating every 0.1 s)."""
from __future__ import annotations

import xml.etree.ElementTree as ET

from riser_msgs_py import dds_profile

NS = {"f": "http://www.eprosima.com"}


def test_the_profile_is_named_unless_the_environment_chose_one_or_another_middleware():
    env: dict[str, str] = {}
    assert dds_profile.use_project_profile(env) and env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile.PROFILE)
    for chosen in ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/site/fastdds.xml"},
                   {"FASTDDS_DEFAULT_PROFILES_FILE": "/site/fastdds.xml"},
                   {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}):
        env = dict(chosen)
        assert not dds_profile.use_project_profile(env) and env == chosen, chosen  # a site's choice wins
    env = {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "FASTRTPS_DEFAULT_PROFILES_FILE": ""}
    assert dds_profile.use_project_profile(env) and env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile.PROFILE)


def test_the_profile_file_is_the_default_participant_with_32_peer_ports_and_quarter_second_announcements():
    root = ET.parse(dds_profile.PROFILE).getroot()
    (participant,) = root.findall("f:profiles/f:participant", NS)
    assert participant.get("is_default_profile") == "true"
    rtps = participant.find("f:rtps", NS)
    used = [t.text for t in rtps.findall("f:userTransports/f:transport_id", NS)]
    assert rtps.findtext("f:useBuiltinTransports", namespaces=NS) == "false"
    descriptors = {d.findtext("f:transport_id", namespaces=NS): d
                   for d in root.findall("f:profiles/f:transport_descriptors/f:transport_descriptor", NS)}
    # the built-in pair (shared memory and UDPv4), each with the wider peer range
    assert sorted(descriptors[t].findtext("f:type", namespaces=NS) for t in used) == ["SHM", "UDPv4"]
    assert all(int(descriptors[t].findtext("f:maxInitialPeersRange", namespaces=NS)) == 32 for t in used)
    lease = rtps.find("f:builtin/f:discovery_config/f:leaseAnnouncement", NS)
    assert int(lease.findtext("f:sec", namespaces=NS)) + int(lease.findtext("f:nanosec", namespaces=NS)) * 1e-9 == 0.25


def test_every_data_writer_heartbeats_its_unacknowledged_samples_every_tenth_of_a_second():
    """Fast DDS's default is 3 s: a reliable reader that missed a sample delivers nothing newer on the topic until
    the repair the writer's heartbeat starts."""
    root = ET.parse(dds_profile.PROFILE).getroot()
    (writer,) = root.findall("f:profiles/f:data_writer", NS)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("f:times/f:heartbeatPeriod", NS)
    assert int(period.findtext("f:sec", namespaces=NS)) + int(period.findtext("f:nanosec", namespaces=NS)) * 1e-9 == 0.1
