<?xml version="1.0"?>
<!--
  Kinova Gen3 7-DoF arm (spherical wrist, with the bracelet vision module) and a simple
  two-finger parallel gripper, written for dct-drake.

  Kinematics, limits and inertias are Kinova's published numbers (kortex_description
  gen3_macro.xacro and the Gen3 user guide; see models/README.md). Kinova's meshes are not
  shipped: visual and collision geometry are primitives sized to the real links (about 9 cm
  outer diameter at the shoulder, 7 cm at the wrist), so collision queries are meaningful.

  Frames worth knowing (all documented in models/README.md):
    base_link           robot base, z up, bottom face at z = 0 (weld it to the world).
    end_effector_link   Kinova's tool-flange ("interface") frame, z out of the flange.
    camera_color_frame  wrist colour camera, optical convention (z forward, x right, y down).
    camera_depth_frame  wrist depth camera, same convention.
    grasp_frame         TCP between the fingertips: end_effector_link moved 0.13 m along +z.

  The gripper is kept open (fixed joints) and adds no degrees of freedom: nq = nv = 7 once
  base_link is welded. "continuous" joints are parsed by Drake as revolute joints with
  infinite position limits.
-->
<robot name="gen3">
  <material name="kinova_grey">
    <color rgba="0.75 0.75 0.77 1"/>
  </material>
  <material name="kinova_dark">
    <color rgba="0.20 0.20 0.22 1"/>
  </material>
  <material name="gripper_black">
    <color rgba="0.10 0.10 0.10 1"/>
  </material>

  <!-- ============================ links of the arm ============================ -->
  <link name="base_link">
    <inertial>
      <origin xyz="-0.000648 -0.000166 0.084487" rpy="0 0 0"/>
      <mass value="1.697"/>
      <inertia ixx="0.004622" ixy="9e-06" ixz="6e-05" iyy="0.004495" iyz="9e-06" izz="0.002079"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.078215" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.15643"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.078215" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.15643"/></geometry>
    </collision>
  </link>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="-2.3e-05 -0.010364 -0.07336" rpy="0 0 0"/>
      <mass value="1.3773"/>
      <inertia ixx="0.00457" ixy="1e-06" ixz="2e-06" iyy="0.004831" iyz="0.000448" izz="0.001409"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0026875 -0.06419" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.12838"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.0026875 -0.06419" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.12838"/></geometry>
    </collision>
  </link>

  <link name="half_arm_1_link">
    <inertial>
      <origin xyz="-4.4e-05 -0.09958 -0.013278" rpy="0 0 0"/>
      <mass value="1.1636"/>
      <inertia ixx="0.011088" ixy="5e-06" ixz="0" iyy="0.001072" iyz="-0.000691" izz="0.011255"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.10519 -0.0031875" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.044" length="0.21038"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.10519 -0.0031875" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.044" length="0.21038"/></geometry>
    </collision>
  </link>

  <link name="half_arm_2_link">
    <inertial>
      <origin xyz="-4.4e-05 -0.006641 -0.117892" rpy="0 0 0"/>
      <mass value="1.1636"/>
      <inertia ixx="0.010932" ixy="0" ixz="-7e-06" iyy="0.011127" iyz="0.000606" izz="0.001043"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0031875 -0.10519" rpy="0 0 0"/>
      <geometry><capsule radius="0.042" length="0.21038"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.0031875 -0.10519" rpy="0 0 0"/>
      <geometry><capsule radius="0.042" length="0.21038"/></geometry>
    </collision>
  </link>

  <link name="forearm_link">
    <inertial>
      <origin xyz="-1.8e-05 -0.075478 -0.015006" rpy="0 0 0"/>
      <mass value="0.9302"/>
      <inertia ixx="0.008147" ixy="-1e-06" ixz="0" iyy="0.000631" iyz="-0.0005" izz="0.008316"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.104215 -0.0031875" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.040" length="0.20843"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.104215 -0.0031875" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.040" length="0.20843"/></geometry>
    </collision>
  </link>

  <link name="spherical_wrist_1_link">
    <inertial>
      <origin xyz="1e-06 -0.009432 -0.063883" rpy="0 0 0"/>
      <mass value="0.6781"/>
      <inertia ixx="0.001596" ixy="0" ixz="0" iyy="0.001607" iyz="0.000256" izz="0.000399"/>
    </inertial>
    <visual>
      <origin xyz="0 0.000087525 -0.052965" rpy="0 0 0"/>
      <geometry><capsule radius="0.036" length="0.10593"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.000087525 -0.052965" rpy="0 0 0"/>
      <geometry><capsule radius="0.036" length="0.10593"/></geometry>
    </collision>
  </link>

  <link name="spherical_wrist_2_link">
    <inertial>
      <origin xyz="1e-06 -0.045483 -0.00965" rpy="0 0 0"/>
      <mass value="0.6781"/>
      <inertia ixx="0.001641" ixy="0" ixz="0" iyy="0.00041" iyz="-0.000278" izz="0.001641"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.052965 -0.000087525" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.035" length="0.10593"/></geometry>
      <material name="kinova_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.052965 -0.000087525" rpy="1.5707963267949 0 0"/>
      <geometry><capsule radius="0.035" length="0.10593"/></geometry>
    </collision>
  </link>

  <!-- The bracelet carries the vision module; its housing is the box on the camera side
       (-y here, +y in end_effector_link), ending 5 mm behind the camera frames so that a
       camera placed at camera_color_frame does not render the inside of a box. -->
  <link name="bracelet_link">
    <inertial>
      <origin xyz="0.000281 0.011402 -0.029798" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000587" ixy="3e-06" ixz="3e-06" iyy="0.000369" iyz="-0.000118" izz="0.000609"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0307625" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.061525"/></geometry>
      <material name="kinova_dark"/>
    </visual>
    <visual>
      <origin xyz="0 -0.049 -0.0325" rpy="0 0 0"/>
      <geometry><box size="0.045 0.038 0.042"/></geometry>
      <material name="kinova_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0307625" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.061525"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.049 -0.0325" rpy="0 0 0"/>
      <geometry><box size="0.045 0.038 0.042"/></geometry>
    </collision>
  </link>

  <!-- Massless frames, welded. -->
  <link name="end_effector_link"/>
  <link name="camera_color_frame"/>
  <link name="camera_depth_frame"/>
  <link name="grasp_frame"/>

  <!-- ============================== joints ============================== -->
  <joint name="joint_1" type="continuous">
    <origin xyz="0 0 0.15643" rpy="3.1416 0 0"/>
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>

  <joint name="joint_2" type="revolute">
    <origin xyz="0 0.005375 -0.12838" rpy="1.5708 0 0"/>
    <parent link="shoulder_link"/>
    <child link="half_arm_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.24" upper="2.24" effort="39" velocity="1.3963"/>
  </joint>

  <joint name="joint_3" type="continuous">
    <origin xyz="0 -0.21038 -0.006375" rpy="-1.5708 0 0"/>
    <parent link="half_arm_1_link"/>
    <child link="half_arm_2_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>

  <joint name="joint_4" type="revolute">
    <origin xyz="0 0.006375 -0.21038" rpy="1.5708 0 0"/>
    <parent link="half_arm_2_link"/>
    <child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.57" upper="2.57" effort="39" velocity="1.3963"/>
  </joint>

  <joint name="joint_5" type="continuous">
    <origin xyz="0 -0.20843 -0.006375" rpy="-1.5708 0 0"/>
    <parent link="forearm_link"/>
    <child link="spherical_wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>

  <joint name="joint_6" type="revolute">
    <origin xyz="0 0.00017505 -0.10593" rpy="1.5708 0 0"/>
    <parent link="spherical_wrist_1_link"/>
    <child link="spherical_wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="9" velocity="1.2218"/>
  </joint>

  <joint name="joint_7" type="continuous">
    <origin xyz="0 -0.10593 -0.00017505" rpy="-1.5708 0 0"/>
    <parent link="spherical_wrist_2_link"/>
    <child link="bracelet_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>

  <joint name="end_effector" type="fixed">
    <origin xyz="0 0 -0.061525" rpy="3.14159265358979 0 0"/>
    <parent link="bracelet_link"/>
    <child link="end_effector_link"/>
  </joint>

  <!-- rpy (pi, pi, 0) is a half turn about z: optical z = end_effector_link z (out of the
       flange), optical x = -x, optical y = -y (image "down" points from the camera, mounted
       at +y, towards the tool axis). -->
  <joint name="camera_color" type="fixed">
    <origin xyz="0 0.05639 -0.00305" rpy="3.14159265358979 3.14159265358979 0"/>
    <parent link="end_effector_link"/>
    <child link="camera_color_frame"/>
  </joint>

  <joint name="camera_depth" type="fixed">
    <origin xyz="0.0275 0.066 -0.00305" rpy="3.14159265358979 3.14159265358979 0"/>
    <parent link="end_effector_link"/>
    <child link="camera_depth_frame"/>
  </joint>

  <!-- ============== two-finger parallel gripper (kept open, 70 mm gap) ============== -->
  <!-- Palm: 88 mm (x, finger travel direction) x 50 mm (y) x 75 mm (z, along the tool axis),
       starting at the flange. Fingers: 10 x 22 x 70 mm pads, inner faces 70 mm apart,
       tips 0.145 m from the flange. Total gripper mass 0.5 kg. -->
  <link name="gripper_palm">
    <inertial>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00027083" ixy="0" ixz="0" iyy="0.00044563" iyz="0" izz="0.00034147"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.088 0.05 0.075"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.088 0.05 0.075"/></geometry>
    </collision>
  </link>

  <link name="gripper_left_finger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.2433e-05" ixy="0" ixz="0" iyy="2.0833e-05" iyz="0" izz="2.4333e-06"/>
    </inertial>
    <visual>
      <geometry><box size="0.01 0.022 0.07"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <geometry><box size="0.01 0.022 0.07"/></geometry>
    </collision>
  </link>

  <link name="gripper_right_finger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.2433e-05" ixy="0" ixz="0" iyy="2.0833e-05" iyz="0" izz="2.4333e-06"/>
    </inertial>
    <visual>
      <geometry><box size="0.01 0.022 0.07"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <geometry><box size="0.01 0.022 0.07"/></geometry>
    </collision>
  </link>

  <joint name="gripper_mount" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="end_effector_link"/>
    <child link="gripper_palm"/>
  </joint>

  <joint name="gripper_left_finger_joint" type="fixed">
    <origin xyz="0.04 0 0.11" rpy="0 0 0"/>
    <parent link="gripper_palm"/>
    <child link="gripper_left_finger"/>
  </joint>

  <joint name="gripper_right_finger_joint" type="fixed">
    <origin xyz="-0.04 0 0.11" rpy="0 0 0"/>
    <parent link="gripper_palm"/>
    <child link="gripper_right_finger"/>
  </joint>

  <joint name="grasp_frame_joint" type="fixed">
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
    <parent link="end_effector_link"/>
    <child link="grasp_frame"/>
  </joint>

  <!-- ============ transmissions: one actuator per joint for Drake ============ -->
  <transmission name="joint_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_4_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_5_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_5_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_6_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_6_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_7_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_7"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_7_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
