<?xml version="1.0"?>
<package format="2">
  <name>arplace</name>
  <version>0.2.0</version>
  <description>Models of arplace-drake: a B21-style mobile manipulator with two PowerCube-style arms, a Ridgeback-class base with a Panda-class 7-DOF arm, a kitchen table and a cup.</description>
  <maintainer email="dev@arplace-drake.invalid">arplace-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
