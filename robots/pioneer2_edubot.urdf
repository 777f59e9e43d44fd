<?xml version="1.0"?>
<!--
  The thesis robot: a Pioneer2 mobile base carrying a Robotica Edubot 250 arm,
  reproducing Appendix A of "Reactive Control Composition for Mobile Manipulators"
  (2009) exactly. Appendix A gives millimetres; this file gives metres.

  Links are the coordinate systems of Appendix A: base, manip_base, joint1 ... joint5,
  plus ee (the gripper tip). URDF joints theta1 ... theta5 are Appendix A's joint angles
  with no offsets, each 0 to 180 degrees about its own z axis. Each joint's <origin> is
  the fixed part of Appendix A's transform (URDF rpy = Rz(yaw) Ry(pitch) Rx(roll)):

    manip_base  A.7-A.9   X = y + 125, Y = -x, Z = z + 119.5  -> (0.125, 0, 0.1195), Rz(-90 deg)
    theta1      A.13-A.15 rotation about z at the manipulator base
    theta2      A.21-A.23 68.75 mm on X, 72 mm on Z, Ry(-135 deg) Rx(-90 deg), then theta2 about z
    theta3      A.27-A.29 160 mm on X, Rz(-90 deg), then theta3 about z
    theta4      A.33-A.35 92 mm on X, Ry(90 deg), then theta4 about z
    theta5      A.39-A.41 45.75 mm on Z, Rx(90 deg), then theta5 about z
    ee          not in Appendix A: 100 mm along x of joint5 (our choice; see docs/robots.md)

  Appendix A puts the manipulator base 119.5 mm above the base frame although section 5.1
  gives the Pioneer2 as 21.5 cm high; we follow Appendix A (docs/robots.md).
  Velocity limits (1.5708 rad/s = 90 deg/s per servo) are our choice; the thesis gives none.
  Kinematics only: no inertias or meshes.
-->
<robot name="pioneer2_edubot">
  <link name="base"/>
  <link name="manip_base"/>
  <link name="joint1"/>
  <link name="joint2"/>
  <link name="joint3"/>
  <link name="joint4"/>
  <link name="joint5"/>
  <link name="ee"/>

  <joint name="manip_base_mount" type="fixed">
    <parent link="base"/>
    <child link="manip_base"/>
    <origin xyz="0.125 0 0.1195" rpy="0 0 -1.5707963267948966"/>
  </joint>

  <joint name="theta1" type="revolute">
    <parent link="manip_base"/>
    <child link="joint1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1" velocity="1.5707963267948966"/>
  </joint>

  <joint name="theta2" type="revolute">
    <parent link="joint1"/>
    <child link="joint2"/>
    <origin xyz="0.06875 0 0.072" rpy="-1.5707963267948966 -2.356194490192345 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1" velocity="1.5707963267948966"/>
  </joint>

  <joint name="theta3" type="revolute">
    <parent link="joint2"/>
    <child link="joint3"/>
    <origin xyz="0.16 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1" velocity="1.5707963267948966"/>
  </joint>

  <joint name="theta4" type="revolute">
    <parent link="joint3"/>
    <child link="joint4"/>
    <origin xyz="0.092 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1" velocity="1.5707963267948966"/>
  </joint>

  <joint name="theta5" type="revolute">
    <parent link="joint4"/>
    <child link="joint5"/>
    <origin xyz="0 0 0.04575" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1" velocity="1.5707963267948966"/>
  </joint>

  <joint name="ee_fixed" type="fixed">
    <parent link="joint5"/>
    <child link="ee"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
</robot>
