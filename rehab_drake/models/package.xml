<?xml version="1.0"?>
<package format="2">
  <name>rehab_drake</name>
  <version>0.1.0</version>
  <description>SDFormat models of the rehabilitation robots and limbs of rehab_drake.</description>
  <maintainer email="maintainers@rehab-drake.invalid">rehab_drake maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>
