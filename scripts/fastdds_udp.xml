<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for run_scenario.sh with USV_TRANSPORT=udp: every message over UDP on
     127.0.0.1, no shared memory (no /dev/shm ports), so no run can meet the start-up hang
     in Fast DDS's shared-memory port recovery (eProsima/Fast-DDS#6485, docs/reliability.md).
     With it the script sets ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps
     leaves the transports to this file; discovery stays on this machine all the same: the
     only transport sends on the loopback interface, and participants find each other by
     unicast to 127.0.0.1 (initial peers), probing participant ids 0..119 (maxInitialPeersRange:
     the 250 ports of a domain hold 120 participants), which run_scenario.sh checks.
     Data sharing (Fast DDS's own shared-memory delivery) is off as well.
     The 0.1 s heartbeat is that of scripts/fastdds_profiles.xml (see there). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>usv_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>120</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="usv_formation_udp" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>usv_udp_loopback</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="usv_formation_writer" is_default_profile="true">
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  <data_reader profile_name="usv_formation_reader" is_default_profile="true">
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_reader>
</profiles>
