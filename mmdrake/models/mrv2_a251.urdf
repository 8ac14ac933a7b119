<?xml version="1.0"?>
<!--
  Denning MRV-2 synchro-drive base with a CRS A251 5-DOF arm and gripper, as one
  kinematic chain (Cameron et al. 1993, section 3): the base is just another joint.

  Chain (the paper's modified-DH mechanism description, Craig's convention; each
  joint <origin> is RotX(alpha) TransX(a) TransZ(d) RotZ(theta offset), the joint
  turns about its +z):
    base_x, base_y   prismatic, world x and y: the synchro-drive body translates but
                     never rotates (row 1 of the paper's description).
    steer            revolute about the base's z: the direction the three wheels
                     point. The paper's row 2 (theta = -q1) cancels the steering
                     angle, so the arm mount is fixed to the body and `steer` turns
                     only the wheel assembly, a branch of its own carrying the small
                     cube on the top edge of the base that shows the wheel heading.
    waist            q3, about the vertical, origin on the base axis at the shoulder
                     height (base top 0.61 m + 0.254 m).
    shoulder         q4, alpha = -pi/2, theta offset -pi/2: q4 = 0 is straight up.
    elbow            q5, a = L4 = 0.254 m.
    wrist_tilt       q6, a = L5 = 0.254 m, theta offset +pi/2.
    wrist_twist      q7, alpha = +pi/2.
    gripper_tip      frame at d = L6 = 0.152 m along the twist axis: the end effector.
  All arm angles zero: the arm points straight up. The tip's world x is then
  x + L4 cos(q3) sin(q4) + L5 cos(q3) sin(q4+q5) + L6 cos(q3) sin(q4+q5+q6).

  Published figures (paper 5.1, CRS A255 guide; see shared hardware.md): base 0.686 m
  across and 0.61 m tall; steering 75 deg/s (1.309 rad/s); drive 1.22 m/s; link
  lengths; arm joint speeds 210 deg/s (3.665 rad/s) for waist, shoulder and elbow,
  675 deg/s (11.78 rad/s) wrist tilt, 1350 deg/s (23.56 rad/s) wrist twist; arm mass
  17 kg in all; payload 1 kg (not modelled as mass).

  ESTIMATES (not published anywhere found): every joint range; the split of the
  17 kg arm mass over its links (turret 6, upper arm 5, forearm 3.5, wrist 1.5,
  gripper 1.0 kg); the base mass (80 kg) and the wheel assembly (1 kg); all
  inertias (solid cylinders and spheres of the collision shapes' size); the limb
  radii of the collision shapes.

  ACTUATORS (every joint; used only in dynamic mode, `dynamics: {enabled: true}`):
  a <transmission> per joint, its effort limit the joint's <limit effort>. ESTIMATES
  (no published torque figure found), from the A255's gear ratios (72:1 on joints
  1-3, 16:1 wrist tilt, 8:1 wrist twist, harmonic drives) and its top speeds, which
  put the motors at 2520 rpm (joints 1-3: 3.665 rad/s x 72) and 1800 rpm (the wrist:
  11.78 x 16 = 23.56 x 8 = 188 rad/s, one motor type). Assumed peak motor torques of
  0.8 N m (joints 1-3) and 0.4 N m (wrist), through an 80 % efficient drive:
    waist, shoulder, elbow  0.8 x 72 x 0.8 = 46 N m
    wrist_tilt              0.4 x 16 x 0.8 = 5.1 N m
    wrist_twist             0.4 x  8 x 0.8 = 2.6 N m
  (check: the shoulder holds the arm stretched out level with its 1 kg nominal
  payload, 39 N m with these masses, with 18 % to spare). The wheels' steering
  10 N m (estimate). base_x and base_y: the wheels' traction, 0.5 x 98 kg x 9.81
  = 480 N (friction coefficient 0.5, estimate), as 340 N on each axis: the square
  inscribed in the friction disc, so the horizontal force never passes the
  traction in any direction (recomputed with the payload, mmdrake/sim/dynamics.py).

  Collision geometry: named "limb_*" (cylindrical fields: capsules and cylinders
  about each limb's axis) and "joint_*" (spherical fields about each joint), used
  by the avoid-static-obstacle schema (paper 4.2). The wheel indicator is visual only.
-->
<robot name="mrv2_a251">
  <material name="base_grey"><color rgba="0.35 0.37 0.40 1"/></material>
  <material name="arm_orange"><color rgba="0.93 0.52 0.13 1"/></material>
  <material name="arm_light"><color rgba="0.85 0.85 0.82 1"/></material>
  <material name="dark"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="indicator_red"><color rgba="0.85 0.10 0.10 1"/></material>

  <link name="base_x_link"/>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0.305"/>
      <mass value="80.0"/>
      <inertia ixx="4.83" ixy="0" ixz="0" iyy="4.83" iyz="0" izz="4.71"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.335"/>
      <geometry><cylinder radius="0.343" length="0.55"/></geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.61"/>
      <geometry><cylinder radius="0.345" length="0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision name="limb_base">
      <origin xyz="0 0 0.305"/>
      <geometry><cylinder radius="0.343" length="0.61"/></geometry>
    </collision>
  </link>

  <link name="wheels">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <!-- Three wheels under the body, rolling along this frame's x. -->
    <visual>
      <origin xyz="0.22 0 0.06" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.11 0.1905 0.06" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.11 -0.1905 0.06" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="dark"/>
    </visual>
    <!-- The small cube on the top edge of the base: the wheels' heading. -->
    <visual>
      <origin xyz="0.30 0 0.635"/>
      <geometry><box size="0.05 0.05 0.05"/></geometry>
      <material name="indicator_red"/>
    </visual>
  </link>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 -0.127"/>
      <mass value="6.0"/>
      <inertia ixx="0.0444" ixy="0" ixz="0" iyy="0.0444" iyz="0" izz="0.0243"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.127"/>
      <geometry><cylinder radius="0.09" length="0.254"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision name="limb_turret">
      <origin xyz="0 0 -0.127"/>
      <geometry><cylinder radius="0.09" length="0.254"/></geometry>
    </collision>
    <collision name="joint_waist">
      <origin xyz="0 0 -0.254"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.127 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.00625" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.254"/></geometry>
      <material name="arm_light"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision name="limb_upper_arm">
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><drake:capsule radius="0.05" length="0.254"/></geometry>
    </collision>
    <collision name="joint_shoulder">
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <link name="forearm">
    <inertial>
      <origin xyz="0.127 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.00354" ixy="0" ixz="0" iyy="0.0206" iyz="0" izz="0.0206"/>
    </inertial>
    <visual>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.254"/></geometry>
      <material name="arm_light"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision name="limb_forearm">
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><drake:capsule radius="0.045" length="0.254"/></geometry>
    </collision>
    <collision name="joint_elbow">
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <link name="wrist">
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision name="joint_wrist">
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>

  <link name="gripper">
    <inertial>
      <origin xyz="0 0 0.076"/>
      <mass value="1.0"/>
      <inertia ixx="0.00223" ixy="0" ixz="0" iyy="0.00223" iyz="0" izz="0.00061"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04"/>
      <geometry><box size="0.06 0.08 0.05"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0.025 0.11"/>
      <geometry><box size="0.02 0.012 0.084"/></geometry>
      <material name="arm_light"/>
    </visual>
    <visual>
      <origin xyz="0 -0.025 0.11"/>
      <geometry><box size="0.02 0.012 0.084"/></geometry>
      <material name="arm_light"/>
    </visual>
    <collision name="limb_gripper">
      <origin xyz="0 0 0.076"/>
      <geometry><drake:capsule radius="0.035" length="0.082"/></geometry>
    </collision>
  </link>

  <frame name="gripper_tip" link="gripper" xyz="0 0 0.152" rpy="0 0 0"/>

  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="340" velocity="1.22"/>
  </joint>
  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base"/>
    <axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="340" velocity="1.22"/>
  </joint>
  <joint name="steer" type="continuous">
    <parent link="base"/>
    <child link="wheels"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="1.309"/>
  </joint>
  <joint name="waist" type="revolute">
    <parent link="base"/>
    <child link="turret"/>
    <origin xyz="0 0 0.864"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054" upper="3.054" effort="46" velocity="3.665"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin rpy="0 -1.5707963267948966 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.92" upper="1.92" effort="46" velocity="3.665"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.254 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.18" upper="2.18" effort="46" velocity="3.665"/>
  </joint>
  <joint name="wrist_tilt" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.254 0 0" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.92" upper="1.92" effort="5.1" velocity="11.78"/>
  </joint>
  <joint name="wrist_twist" type="revolute">
    <parent link="wrist"/>
    <child link="gripper"/>
    <origin rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="2.6" velocity="23.56"/>
  </joint>

  <!-- One actuator per joint (effort limits: the estimates above). -->
  <transmission name="base_x_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="base_x"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="base_x_motor"/>
  </transmission>
  <transmission name="base_y_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="base_y"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="base_y_motor"/>
  </transmission>
  <transmission name="steer_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="steer"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="steer_motor"/>
  </transmission>
  <transmission name="waist_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="waist"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="waist_motor"/>
  </transmission>
  <transmission name="shoulder_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_motor"/>
  </transmission>
  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_motor"/>
  </transmission>
  <transmission name="wrist_tilt_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_tilt"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_tilt_motor"/>
  </transmission>
  <transmission name="wrist_twist_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_twist"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_twist_motor"/>
  </transmission>
</robot>
