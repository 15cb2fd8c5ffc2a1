<?xml version="1.0" encoding="UTF-8"?>
<!-- Discovery profile for a robot whose IK runs on another computer over a link that may drop (docs/faults.md):
     as fastdds_localhost.xml, with a 15 s lease, longer than the link cuts it rides through. While the lease
     lasts, both sides keep each other and data resumes as soon as the link is back; a cut longer than the
     lease needs a new discovery (slower). The cost: a dead node stays listed 15 s. Discovery stays unicast:
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST plus ROS_STATIC_PEERS naming the other computer. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="coman_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>15</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
