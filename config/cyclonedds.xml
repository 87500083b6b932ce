<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration of the liod service (CYCLONEDDS_URI in liod.service). -->
<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface autodetermine="true"/></Interfaces></General></Domain></CycloneDDS>
