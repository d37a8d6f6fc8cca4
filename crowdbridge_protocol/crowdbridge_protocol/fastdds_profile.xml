<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS settings of every crowdbridge node (crowdbridge_protocol/qos.py:
  use_fastdds_profile).  A reliable reader that misses a sample (a full
  shared-memory port under load) holds back every later sample of that
  writer until the writer's next heartbeat repairs the gap.  Fast DDS's
  default heartbeat period is 3 s: longer than the recorder's drain, so the
  tail of a host's replies went missing from ~1 recording in 6.  50 ms
  repairs a gap well within the drain.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="crowdbridge_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
