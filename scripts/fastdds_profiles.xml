<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for every node of ours (scripts/env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE).
     A reliable writer repairs a sample a reader missed (a full shared-memory queue in a
     starved process) when its heartbeat makes the reader ask for it again; Fast DDS
     sends one every 3 s by default, which at 5x real time is 1500 steps: past the
     1000-sample history, so the sample is lost for good. 0.1 s repairs it within ~50
     steps. ROS QoS (history, reliability, durability) still comes from the nodes. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="usv_formation_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
