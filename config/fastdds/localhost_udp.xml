<?xml version="1.0" encoding="UTF-8" ?>
<!-- The graph's default DDS transport on one host: what ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
     sets up (unicast discovery through 127.0.0.1 initial peers, no multicast) but over UDPv4
     alone, without Fast DDS's shared-memory transport: a process killed (SIGKILL) while it held
     the mutex of its shared-memory port stalled every process sending to it for 1-3 s
     (docs/reliability.md, "A killed node never stalls the others"). Loaded by sanm_common as
     FASTRTPS_DEFAULT_PROFILES_FILE with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, only
     when the user set neither. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>sanm_udp</transport_id>
      <type>UDPv4</type>
      <!-- participants a host's graph may hold: 12 vehicles + plant, ground station nodes,
           recorder, monitors, live view, ros2 CLI daemon (LOCALHOST mode uses 32) -->
      <maxInitialPeersRange>64</maxInitialPeersRange>
      <!-- [bytes] socket buffers: with the default 208 KiB the receive buffers of a busy
           process overflowed (11951 datagrams dropped, /proc/net/snmp RcvbufErrors, in the
           two runs of tests/integration/test_identity.py: a second graph on the domain);
           the kernel caps them at net.core.rmem_max / wmem_max -->
      <sendBufferSize>1048576</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sanm_localhost_udp" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a unicast metatraffic locator keeps Fast DDS from adding its multicast one -->
        <metatrafficUnicastLocatorList>
          <locator/>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>sanm_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
