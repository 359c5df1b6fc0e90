<?xml version="1.0"?>
<package format="2">
  <name>dct_drake_models</name>
  <version>0.1.0</version>
  <description>
    Models of the dct-drake work cell: a Kinova Gen3 7-DoF arm with a simple parallel gripper
    and wrist camera frames (written from Kinova's published numbers, primitive geometry only),
    a table, and the default work-cell model directives. Loads offline: every URI is
    package://dct_drake_models/...
  </description>
  <maintainer email="dct-drake@example.invalid">dct-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
