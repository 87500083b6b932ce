<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS settings of the liod service (installed as /etc/liod/cyclonedds.xml; the unit sets
  CYCLONEDDS_URI=file:///etc/liod/cyclonedds.xml). Cyclone DDS 0.10 reads this file first and
  liod's own keys (publish.domain_id, dds_interface, dds_multicast, dds_peers in
  /etc/liod/liod.yaml) after it, so a key that is set wins over this file; the startup log names
  the interface, domain and multicast in use and where each came from (src/publish/DDS_NETWORK.md).

  What to change, and where:
    - the network interface: preferably publish.dds_interface in liod.yaml (liod checks the name,
      logs it and binds its receive sockets to it). Or uncomment <Interfaces> below - but not
      both with different interfaces: Cyclone would use both, so liod refuses to start.
      On a robot whose LiDAR has its own network port, name the robot network's interface: the
      pose must not go out on the LiDAR's port.
    - multicast: publish.dds_multicast in liod.yaml, or AllowMulticast below. "true" is what ROS 2
      nodes expect by default; "spdp" uses multicast for discovery only (WiFi); "false" needs
      peers (Discovery/Peers below, or publish.dds_peers).
    - the domain: publish.domain_id in liod.yaml, or ROS_DOMAIN_ID in the environment (the unit's
      Environment=). Keep id="any" here: a section for another domain id is ignored by Cyclone.
  ROS 2 nodes on other computers need the same domain and a network they share with this one.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <!-- The interface DDS uses. Uncomment and set the name (or address="192.168.1.10"), or leave
           it commented and set publish.dds_interface (empty: liod picks the first up,
           non-loopback, multicast-capable interface and warns when there are several). -->
      <!--
      <Interfaces>
        <NetworkInterface name="eth0"/>
      </Interfaces>
      -->
      <!-- default: multicast on wired networks, discovery-only (spdp) on WiFi. -->
      <AllowMulticast>default</AllowMulticast>
    </General>
    <Discovery>
      <!-- Fixed, predictable ports (7400 + 250 x domain + 10 + 2 x index), so that unicast
           peers and firewalls know them; 32 participants per host and domain. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <!-- Unicast discovery (needed when multicast is off or blocked): one Peer per computer.
      <Peers>
        <Peer address="192.168.1.20"/>
      </Peers>
      -->
    </Discovery>
  </Domain>
</CycloneDDS>
