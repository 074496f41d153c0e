<?xml version="1.0" encoding="UTF-8"?>
<!--
  The Fast DDS profile of this package's node processes (nodes.runner sets
  FASTRTPS_DEFAULT_PROFILES_FILE to it unless one is set already).

  A participant announces itself every 0.5 s, not every 3 s (Fast DDS's default): a new
  participant that misses a busy process's first answer (a ros2 CLI call) hears it within
  0.5 s instead of up to 3 s. Measured in docs/decisions.md.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="hexapod_compliance_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
