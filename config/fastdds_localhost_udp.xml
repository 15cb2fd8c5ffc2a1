<?xml version="1.0" encoding="UTF-8"?>
<!-- Discovery profile of the IK processes on the robot's computer (coman_bringup.env.ik_transport_env): as
     fastdds_localhost.xml, but UDP on the loopback only, no shared memory. Why: the IK is the process the fault
     runs kill -9 (and a crash is the same), and a participant killed while it uses Fast DDS's shared-memory ports
     can leave them unusable to the others (Fast DDS issues 5469, 4728: measured here once in ~20 runs of 50
     failovers, after which no new standby's services ever answered the supervisor). Over UDP the kernel owns
     every resource a killed process had. Used with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (LOCALHOST would
     replace these transports with rmw's shared memory + UDP); the peers are the ones LOCALHOST gives: 127.0.0.1,
     32 participants. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="coman_ik_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>5</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
        <!-- a unicast locator of its own: no multicast locator is made (as rmw does for LOCALHOST) -->
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4>
            <address>127.0.0.1</address>
          </udpv4>
        </locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
