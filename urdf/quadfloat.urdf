<?xml version="1.0"?>
<robot name="quadfloat">
  <material name="pontoon">
    <color rgba="0.95 0.6 0.1 1" />
  </material>
  <material name="frame">
    <color rgba="0.25 0.25 0.25 1" />
  </material>
  <material name="electronics">
    <color rgba="0.1 0.3 0.6 1" />
  </material>
  <material name="rotor_cw">
    <color rgba="0.2 0.7 0.3 0.8" />
  </material>
  <material name="rotor_ccw">
    <color rgba="0.8 0.2 0.2 0.8" />
  </material>
  <material name="sensor">
    <color rgba="0.1 0.1 0.1 1" />
  </material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.8319" />
      <inertia ixx="0.002593" ixy="0" ixz="0" iyy="0.002866" iyz="0" izz="0.004049" />
    </inertial>
    <!-- pontoon_bar_1 -->
    <visual>
      <origin xyz="0 0 0.00765791119" rpy="0 0 0.785398163" />
      <geometry>
        <box size="0.3398125 0.08 0.05" />
      </geometry>
      <material name="pontoon" />
    </visual>
    <!-- pontoon_bar_2 -->
    <visual>
      <origin xyz="0 0 0.00765791119" rpy="0 0 -0.785398163" />
      <geometry>
        <box size="0.3398125 0.08 0.05" />
      </geometry>
      <material name="pontoon" />
    </visual>
    <!-- electronics_box -->
    <visual>
      <origin xyz="0 0 0.0526579112" rpy="0 0 0" />
      <geometry>
        <box size="0.1 0.06 0.04" />
      </geometry>
      <material name="electronics" />
    </visual>
    <!-- arm_1 -->
    <visual>
      <origin xyz="-0.04 -0.04 0.0386579112" rpy="0 0 -2.35619449" />
      <geometry>
        <box size="0.113137085 0.012 0.012" />
      </geometry>
      <material name="frame" />
    </visual>
    <!-- arm_2 -->
    <visual>
      <origin xyz="-0.04 0.04 0.0386579112" rpy="0 0 2.35619449" />
      <geometry>
        <box size="0.113137085 0.012 0.012" />
      </geometry>
      <material name="frame" />
    </visual>
    <!-- arm_3 -->
    <visual>
      <origin xyz="0.04 -0.04 0.0386579112" rpy="0 0 -0.785398163" />
      <geometry>
        <box size="0.113137085 0.012 0.012" />
      </geometry>
      <material name="frame" />
    </visual>
    <!-- arm_4 -->
    <visual>
      <origin xyz="0.04 0.04 0.0386579112" rpy="0 0 0.785398163" />
      <geometry>
        <box size="0.113137085 0.012 0.012" />
      </geometry>
      <material name="frame" />
    </visual>
  </link>
  <link name="rotor_1">
    <!-- rotor_1 -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.063862915" length="0.004" />
      </geometry>
      <material name="rotor_cw" />
    </visual>
  </link>
  <joint name="rotor_1_joint" type="fixed">
    <parent link="base_link" />
    <child link="rotor_1" />
    <origin xyz="-0.08 -0.08 0.0446579112" rpy="0 -0 0" />
  </joint>
  <link name="rotor_2">
    <!-- rotor_2 -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.063862915" length="0.004" />
      </geometry>
      <material name="rotor_ccw" />
    </visual>
  </link>
  <joint name="rotor_2_joint" type="fixed">
    <parent link="base_link" />
    <child link="rotor_2" />
    <origin xyz="-0.08 0.08 0.0446579112" rpy="0 -0 0" />
  </joint>
  <link name="rotor_3">
    <!-- rotor_3 -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.063862915" length="0.004" />
      </geometry>
      <material name="rotor_ccw" />
    </visual>
  </link>
  <joint name="rotor_3_joint" type="fixed">
    <parent link="base_link" />
    <child link="rotor_3" />
    <origin xyz="0.08 -0.08 0.0446579112" rpy="0 -0 0" />
  </joint>
  <link name="rotor_4">
    <!-- rotor_4 -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.063862915" length="0.004" />
      </geometry>
      <material name="rotor_cw" />
    </visual>
  </link>
  <joint name="rotor_4_joint" type="fixed">
    <parent link="base_link" />
    <child link="rotor_4" />
    <origin xyz="0.08 0.08 0.0446579112" rpy="0 -0 0" />
  </joint>
  <link name="imu_link">
    <!-- imu_link -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="0.02 0.02 0.01" />
      </geometry>
      <material name="sensor" />
    </visual>
  </link>
  <joint name="imu_link_joint" type="fixed">
    <parent link="base_link" />
    <child link="imu_link" />
    <origin xyz="0 0 0" rpy="0 -0 0" />
  </joint>
  <link name="lidar_front">
    <!-- lidar_front -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="0.02 0.02 0.01" />
      </geometry>
      <material name="sensor" />
    </visual>
  </link>
  <joint name="lidar_front_joint" type="fixed">
    <parent link="base_link" />
    <child link="lidar_front" />
    <origin xyz="0.1 0 0.07" rpy="0 -0 0" />
  </joint>
  <link name="lidar_left">
    <!-- lidar_left -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="0.02 0.02 0.01" />
      </geometry>
      <material name="sensor" />
    </visual>
  </link>
  <joint name="lidar_left_joint" type="fixed">
    <parent link="base_link" />
    <child link="lidar_left" />
    <origin xyz="0 0.1 0.07" rpy="0 -0 1.57079633" />
  </joint>
</robot>
