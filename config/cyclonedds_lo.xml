<!-- CycloneDDS 0.10 on loopback only (interface lo, multicast off, peer 127.0.0.1): what the
     Go2 bridge and the simulated Go2 generate from their default dds parameters
     (df_driver.unitree.dds.cyclonedds_config_xml). For tools: CYCLONEDDS_URI=file://$PWD/config/cyclonedds_lo.xml -->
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
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
