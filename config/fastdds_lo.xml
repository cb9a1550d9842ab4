<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for df-stack's ROS 2 nodes: discovery and data stay on this machine
     (shared memory, and UDP on 127.0.0.1 only). scripts/env.sh points FASTRTPS_DEFAULT_PROFILES_FILE here. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>df_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>df_udp_lo</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="df_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>df_shm</transport_id>
        <transport_id>df_udp_lo</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
