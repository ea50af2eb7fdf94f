<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14) profiles for every escvs_ros process. Loaded through
  FASTRTPS_DEFAULT_PROFILES_FILE (the FASTDDS_ spelling is not read by this Fast DDS/rmw).

  Only discovery timing is changed: the participant announces itself 10 times at 50 ms right
  after start and then every 250 ms, so a late-joining subscriber matches in well under a
  second instead of waiting for the default 3 s announcement period.

  Transports are left alone on purpose (no userTransports/useBuiltinTransports here): rmw's
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps traffic on loopback, and shared-memory
  transport between local processes stays enabled.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="escvs_default_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period>
                <sec>0</sec>
                <nanosec>50000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="escvs_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>20000000</nanosec>
        </heartbeatPeriod>
        <nackResponseDelay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="escvs_default_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
