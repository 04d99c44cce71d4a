<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults for the quarter-car SIL nodes (applied unless FASTRTPS_DEFAULT_PROFILES_FILE
  is set already). ROS QoS (history, depth, reliability, durability) still comes from the nodes.

  A reliable sample that a busy reader's shared-memory port could not take is resent only after
  the writer's next heartbeat; Fast DDS's default period is 3 s, long enough for a recorder or a
  test to close before the repair arrives. 50 ms makes the repair prompt.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="qc_sil_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
