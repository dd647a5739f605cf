<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a fleet split across machines when shared memory must be off
  (fleet_mission.processes.UDP_ONLY_PROFILE; README "Across machines"). Use it with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET on every machine (FASTRTPS_DEFAULT_PROFILES_FILE, and
  FASTDDS_DEFAULT_PROFILES_FILE for Fast DDS 3).

  UDPv4 is the only transport: no shared memory, so every sample between two participants goes
  through a network interface. Fast DDS takes shared memory between participants that it judges to
  be on one host from a hash of their IPv4 addresses, not from whether they share /dev/shm: where
  that guess is wrong (containers with the host's network and their own /dev/shm, or several
  "machines" on one host) samples are sent where nobody reads them, or a network that does not work
  stays unnoticed. Discovery is the Fast DDS default: multicast 239.255.0.1, then unicast.
  To keep DDS off other networks of a machine, add an interfaceWhiteList with the machine's address
  on the fleet's network to the transport descriptor, e.g.
      <interfaceWhiteList><address>10.77.0.1</address></interfaceWhiteList>
  Where multicast is not routed between the machines, list the other machines as initial peers
  under <builtin>: <initialPeersList><locator><udpv4><address>10.77.0.2</address></udpv4></locator>
  </initialPeersList> (one locator per machine).
  Needs Fast DDS >= 2.0; the Jazzy wheels have 2.14.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>auv_fleet_udp</transport_id>
        <type>UDPv4</type>
        <!-- 4 MiB, not the system default of 208 KiB: the recorder takes every stream of the fleet
             on one socket, and default buffers overflowed (62 datagrams dropped topside,
             RcvbufErrors, in one 40 s lockstep mission of test_two_hosts.py; none in six runs with
             4 MiB), each drop a stall until the writer repairs it. Linux caps it at
             net.core.rmem_max (raise that on each machine if it is lower). -->
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="auv_fleet_udp_only" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>auv_fleet_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
