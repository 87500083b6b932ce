<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS restricted to UDPv4 on 127.0.0.1 (no shared memory, so no /dev/shm/fastrtps_* files
     are left behind) with 127.0.0.1 as initial peer (unicast discovery; lo has no multicast here).
     See shared/docs/TESTING.md. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>liod_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="liod_loopback">
      <rtps>
        <userTransports>
          <transport_id>liod_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
