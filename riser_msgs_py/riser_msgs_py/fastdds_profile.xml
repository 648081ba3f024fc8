<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The project's default Fast DDS participant profile (riser_msgs_py/dds_profile.py points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless the environment already names a profile).

  Why: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST the ROS 2 middleware sends discovery only to the localhost
  ports of participant ids 0..maxInitialPeersRange-1 (4 by default), and a participant re-announces itself
  every 3 s. A graph with more participants than that (launcher, three nodes, recorder, live view, a test's
  probe) or several participants starting at once then waits up to one announcement period, or longer, before
  an older participant and a newcomer see each other. Here: the ports of 32 participant ids, and an
  announcement every 0.25 s (about 0.1 kB per participant and peer port on the loopback, four times a second).

  Every data writer (a ROS publisher) heartbeats its unacknowledged samples every 0.1 s instead of Fast DDS's
  3 s: a reliable reader that missed a sample (its process stalled by a loaded machine, or stopped) delivers
  nothing newer on that topic until the repair, which the writer's heartbeat starts. In a 100 Hz loop that
  must be a tenth of a second, not three. A heartbeat is sent only while a sample is unacknowledged.
  Everything else is Fast DDS's default: shared memory and UDPv4, as its built-in transports.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>riser_shm</transport_id>
        <type>SHM</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>riser_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="riser_twin_default" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>riser_shm</transport_id>
          <transport_id>riser_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="riser_twin_writer_default" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
