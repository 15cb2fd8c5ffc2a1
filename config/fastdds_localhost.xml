<?xml version="1.0" encoding="UTF-8"?>
<!-- Discovery profile for the COMAN graph on one machine (set by the coman command and the tests through
     FASTRTPS_DEFAULT_PROFILES_FILE). A short lease drops dead peers after 5 s instead of 20 s, and more
     initial announcements make a restarted node (the IK after a kill -9) rejoin in well under a second. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="coman_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>5</sec></leaseDuration>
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
