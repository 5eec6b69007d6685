<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for wirefit's tests and a single machine: traffic stays on the
     loopback interface, discovery is unicast to 127.0.0.1 (loopback has no
     multicast), and up to 120 participants per domain can find each other
     (the default's automatic participant indices allow about 10 processes).
     Use: CYCLONEDDS_URI=file:///path/to/cyclonedds-loopback.xml -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>120</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
