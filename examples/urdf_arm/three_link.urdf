<?xml version="1.0"?>
<!-- A 3-link arm in the horizontal plane (joint axes along z): the shoulder driven, elbow and wrist passive.
     Aluminium links of 0.40, 0.35 and 0.30 m; each link's centre of mass lies 5 mm beside its line (the
     cable duct), the elbow's frame is turned by 10 deg about its axis, the wrist's flipped about x (its axis
     then written as -z), and a 0.2 kg encoder is fixed to link 1 at the elbow. -->
<robot name="three_link_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="3.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="8" velocity="10"/>
    <dynamics damping="0.05" friction="0.1"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.19 0.005 0.02" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0004" iyy="0.024" izz="0.024" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="elbow_encoder_mount" type="fixed">
    <parent link="upper_arm"/>
    <child link="elbow_encoder"/>
    <origin xyz="0.40 0 0.03"/>
  </joint>

  <link name="elbow_encoder">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.00005" iyy="0.00005" izz="0.00008" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.40 0 0.05" rpy="0 0 0.17453292519943295"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="10"/>
    <dynamics damping="0.002" friction="0.005"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.175 -0.005 0.0" rpy="0 0 0.1"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" iyy="0.0102" izz="0.0102" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.35 0 0.05" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="10"/>
    <dynamics damping="0.002" friction="0.005"/>
  </joint>

  <link name="hand">
    <inertial>
      <origin xyz="0.15 0.005 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0001" iyy="0.0045" izz="0.0045" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="hand"/>
    <child link="tool"/>
    <origin xyz="0.30 0 0"/>
  </joint>

  <link name="tool"/>

  <transmission name="shoulder_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
