<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS restricted to the loopback interface with unicast discovery (lo has no multicast
     on the test machines); see shared/docs/TESTING.md. Used through CYCLONEDDS_URI by the publish
     unit tests, the liod-echo test and the interop tests. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
