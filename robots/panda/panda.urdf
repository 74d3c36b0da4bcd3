<?xml version="1.0"?>
<!--
  Franka Emika Panda, written by this project from Franka's published kinematics,
  joint limits and the community-identified inertials (see docs/robot.md).
  Collision geometry: primitives (capsules, cylinders, boxes) that follow the real
  link shells closely enough for planning, contacts and the wrist cameras.
  Frames follow franka_description: link0 (base) ... link7, link8 (flange), hand,
  leftfinger / rightfinger. The tool centre point is 0.1034 m along the hand's z.
-->
<robot name="panda">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="dark"><color rgba="0.18 0.18 0.2 1"/></material>

  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.041018 -0.00014 0.049974" rpy="0 0 0"/>
      <mass value="0.629769"/>
      <inertia ixx="0.00315" iyy="0.00388" izz="0.004285" ixy="8.29e-7" ixz="0.00015" iyz="8.23e-6"/>
    </inertial>
    <visual><origin xyz="-0.04 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.14"/></geometry><material name="white"/></visual>
    <collision><origin xyz="-0.04 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.14"/></geometry></collision>
  </link>

  <link name="panda_link1">
    <inertial>
      <origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.70337" iyy="0.70661" izz="0.009117" ixy="-0.000139" ixz="0.006772" iyz="0.019169"/>
    </inertial>
    <visual><origin xyz="0 0 -0.1" rpy="0 0 0"/><geometry><capsule radius="0.065" length="0.11"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 -0.1" rpy="0 0 0"/><geometry><capsule radius="0.065" length="0.11"/></geometry></collision>
  </link>

  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.007962" iyy="0.02811" izz="0.025995" ixy="-0.003925" ixz="0.010254" iyz="0.000704"/>
    </inertial>
    <visual><origin xyz="0 -0.07 0" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.065" length="0.13"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 -0.07 0" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.065" length="0.13"/></geometry></collision>
  </link>

  <link name="panda_link3">
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.037242" iyy="0.036155" izz="0.01083" ixy="-0.004761" ixz="-0.011396" iyz="-0.012805"/>
    </inertial>
    <visual><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><capsule radius="0.06" length="0.12"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><capsule radius="0.06" length="0.12"/></geometry></collision>
    <visual><origin xyz="0.0825 0 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.0825 0 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
  </link>

  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.025853" iyy="0.019552" izz="0.028323" ixy="0.007796" ixz="-0.001332" iyz="0.008641"/>
    </inertial>
    <visual><origin xyz="-0.0825 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.058" length="0.1"/></geometry><material name="white"/></visual>
    <collision><origin xyz="-0.0825 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.058" length="0.1"/></geometry></collision>
  </link>

  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.035549" iyy="0.029474" izz="0.008627" ixy="-0.002117" ixz="-0.004037" iyz="0.000229"/>
    </inertial>
    <visual><origin xyz="0 0.035 -0.16" rpy="0 0 0"/><geometry><capsule radius="0.055" length="0.16"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0.035 -0.16" rpy="0 0 0"/><geometry><capsule radius="0.055" length="0.16"/></geometry></collision>
    <visual><origin xyz="0 0.07 -0.02" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.045" length="0.08"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0.07 -0.02" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.045" length="0.08"/></geometry></collision>
  </link>

  <link name="panda_link6">
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.001964" iyy="0.004354" izz="0.005433" ixy="0.000109" ixz="-0.001158" iyz="0.000341"/>
    </inertial>
    <visual><origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/><geometry><capsule radius="0.05" length="0.09"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/><geometry><capsule radius="0.05" length="0.09"/></geometry></collision>
  </link>

  <link name="panda_link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.012516" iyy="0.010027" izz="0.004815" ixy="-0.000428" ixz="-0.001196" iyz="-0.000741"/>
    </inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
  </link>

  <link name="panda_link8"/>

  <link name="panda_hand">
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" iyy="0.0025" izz="0.0017" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><box size="0.05 0.2 0.055"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><box size="0.05 0.2 0.055"/></geometry></collision>
    <visual><origin xyz="0 0 0.008" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.016"/></geometry><material name="dark"/></visual>
  </link>

  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0.01 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-6" iyy="2.375e-6" izz="7.5e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0 0.01 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.02 0.054"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0.01 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.02 0.054"/></geometry></collision>
  </link>

  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 -0.01 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-6" iyy="2.375e-6" izz="7.5e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0 -0.01 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.02 0.054"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.01 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.02 0.054"/></geometry></collision>
  </link>

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/><child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/><child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/><child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/><child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/><child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/><child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/><child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/><child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/><child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/><child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="100"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/><child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="100"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
</robot>
