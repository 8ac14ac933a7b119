<?xml version="1.0"?>
<!-- Lets Drake's Parser resolve package://mmdrake/... to this folder. -->
<package format="2">
  <name>mmdrake</name>
  <version>0.1.0</version>
  <description>Robot and world models for mmdrake: the Denning MRV-2 base with a CRS A251 arm.</description>
  <maintainer email="mmdrake@localhost">mmdrake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
