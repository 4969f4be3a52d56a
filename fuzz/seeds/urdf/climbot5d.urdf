<?xml version="1.0"?>
<!-- climbot5d: trussclimb's model of a 5-DoF biped climbing robot. Generated geometry; the single source of robot geometry. -->
<!-- Lengths: l1 = 0.25 (g1_grasp to t1), l2 = 0.30, l3 = 0.30, l4 = 0.25 (t3 to g2_grasp); module radius 0.045. -->
<robot name="climbot5d">
  <material name="gripper"><color rgba="0.85 0.45 0.1 1"/></material>
  <material name="module"><color rgba="0.6 0.65 0.7 1"/></material>
  <material name="frame"><color rgba="1 1 1 0"/></material>
  <link name="g1">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.00545" iyz="0" izz="0.00545"/>
    </inertial>
    <visual name="palm">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.18 0.03"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="wrist">
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_left_upper">
      <origin xyz="0 0.0975 -0.0525" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_left_lower">
      <origin xyz="0 0.0975 -0.1275" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_right_upper">
      <origin xyz="0 -0.0975 -0.0525" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_right_lower">
      <origin xyz="0 -0.0975 -0.1275" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
      <material name="gripper"/>
    </visual>
    <collision name="palm">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.18 0.03"/></geometry>
    </collision>
    <collision name="wrist">
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </collision>
    <collision name="finger_left_upper">
      <origin xyz="0 0.0975 -0.0525" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
    </collision>
    <collision name="finger_left_lower">
      <origin xyz="0 0.0975 -0.1275" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
    </collision>
    <collision name="finger_right_upper">
      <origin xyz="0 -0.0975 -0.0525" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
    </collision>
    <collision name="finger_right_lower">
      <origin xyz="0 -0.0975 -0.1275" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
    </collision>
  </link>
  <link name="g1_grasp"/>
  <joint name="g1_grasp_joint" type="fixed">
    <parent link="g1"/>
    <child link="g1_grasp"/>
    <origin xyz="0 0 -0.09" rpy="0 0 0"/>
  </joint>
  <link name="m1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0013395833333333335" ixy="0" ixz="0" iyy="0.0013395833333333335" iyz="0" izz="0.0010125"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="module"/>
    </visual>
    <collision name="tube">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="m2">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00800625" ixy="0" ixz="0" iyy="0.00800625" iyz="0" izz="0.0010125"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
      <material name="module"/>
    </visual>
    <collision name="tube">
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="m3">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00800625" ixy="0" ixz="0" iyy="0.00800625" iyz="0" izz="0.0010125"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
      <material name="module"/>
    </visual>
    <collision name="tube">
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="m4">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0013395833333333335" ixy="0" ixz="0" iyy="0.0013395833333333335" iyz="0" izz="0.0010125"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="module"/>
    </visual>
    <collision name="tube">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="g2">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.00545" iyz="0" izz="0.00545"/>
    </inertial>
    <visual name="palm">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.18 0.03"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="wrist">
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_left_upper">
      <origin xyz="0 0.0975 -0.0525" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_left_lower">
      <origin xyz="0 0.0975 -0.1275" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_right_upper">
      <origin xyz="0 -0.0975 -0.0525" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
      <material name="gripper"/>
    </visual>
    <visual name="finger_right_lower">
      <origin xyz="0 -0.0975 -0.1275" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
      <material name="gripper"/>
    </visual>
    <collision name="palm">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.18 0.03"/></geometry>
    </collision>
    <collision name="wrist">
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </collision>
    <collision name="finger_left_upper">
      <origin xyz="0 0.0975 -0.0525" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
    </collision>
    <collision name="finger_left_lower">
      <origin xyz="0 0.0975 -0.1275" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
    </collision>
    <collision name="finger_right_upper">
      <origin xyz="0 -0.0975 -0.0525" rpy="2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420948"/></geometry>
    </collision>
    <collision name="finger_right_lower">
      <origin xyz="0 -0.0975 -0.1275" rpy="-2.819842099193151 0 0"/>
      <geometry><box size="0.04 0.012 0.09105694150420947"/></geometry>
    </collision>
  </link>
  <link name="g2_grasp"/>
  <joint name="i1" type="revolute">
    <parent link="g1"/>
    <child link="m1"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0471975511965976" effort="40"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <joint name="t1" type="revolute">
    <parent link="m1"/>
    <child link="m2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.0471975511965976" effort="80"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <joint name="t2" type="revolute">
    <parent link="m2"/>
    <child link="m3"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.0471975511965976" effort="80"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <joint name="t3" type="revolute">
    <parent link="m3"/>
    <child link="m4"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.0471975511965976" effort="80"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <joint name="i2" type="revolute">
    <parent link="m4"/>
    <child link="g2"/>
    <origin xyz="0 0 0.16" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0471975511965976" effort="40"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <joint name="g2_grasp_joint" type="fixed">
    <parent link="g2"/>
    <child link="g2_grasp"/>
    <origin xyz="0 0 -0.09" rpy="0 0 0"/>
  </joint>
</robot>
