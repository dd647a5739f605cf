<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of local missions (fleet_mission.processes.ros_environment applies it, with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that rmw_fastrtps adds no transport of its own).

  Every socket is bound to 127.0.0.1: UDPv4 restricted to the loopback interface, plus shared memory
  for data between processes of this host. Discovery is unicast only: no multicast locator, and
  the initial peers are the discovery ports of participants 0..119 on 127.0.0.1 (120 is the most
  participants a domain can have on one host; a scenario may start up to 100 controller processes).
  Twenty initial announcements 100 ms apart (Fast DDS's default is five): a mission's processes
  start within about two seconds of each other, and a participant that came up after the others'
  first burst otherwise learned of them only at their next periodic announcement, 3 s later
  (a 5 s mission took 9.6-12.0 s of wall time with five, 6.7-7.0 s with twenty).
  Interoperates with nodes started with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (ros2 CLI, tools/env.sh).
  The shared-memory queue of each participant holds 4096 samples (see below).
  Needs Fast DDS >= 2.0 (interfaceWhiteList, SHM descriptor); the Jazzy wheels have 2.14.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>auv_fleet_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>120</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>auv_fleet_shm</transport_id>
        <type>SHM</type>
        <!-- 4096 samples waiting per receiving participant, not Fast DDS's 512: with 200 vehicles
             over several processes one step sends the recorder ~800 samples at once, the default
             queue most likely overflowed, each drop waiting for a reliable repair (make bench, fleet200
             grouped: 0.09-0.10x real time and the 160 s limit hit; 0.41-0.48x with 4096). Costs a
             few bytes per slot. The segment stays at Fast DDS's 512 KiB here; fleet_mission gives a
             process that sends more per step than that holds while the recorder lags a copy of
             this profile with a larger one (fleet_mission/dds_segment.py, params/fastdds_*.xml).
             test_dds_profile.py checks that Fast DDS applies both. -->
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="auv_fleet_loopback_only" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>auv_fleet_udp_loopback</transport_id>
          <transport_id>auv_fleet_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <!-- A unicast discovery locator of our own: Fast DDS then adds no default multicast one. -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
