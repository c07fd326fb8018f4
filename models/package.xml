<?xml version="1.0"?>
<package format="2">
  <name>coupled_dmp</name>
  <version>0.1.0</version>
  <description>Models of the coupled-dmp two-arm KUKA iiwa station.</description>
  <maintainer email="dev@coupled-dmp.invalid">coupled-dmp developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
