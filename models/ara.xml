<mujoco model="ara">
  <!--
    ARA hybrid steel-bridge inspection robot: two feet joined by a 6-DoF arm.
    Frame of every foot: x forward, y left, z up, origin on the wheel contact plane under the
    foot's centre (so z = 0 is the surface the foot stands on). The front foot is the root and
    carries the depth camera. Numbers and their sources: models/README.md.
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ara">
      <joint damping="0.5" armature="0.02"/>
      <default class="visual">
        <geom group="2" type="box" contype="0" conaffinity="0" density="0" rgba="0.55 0.57 0.6 1"/>
      </default>
      <default class="collision">
        <!-- robot parts touch the world (bit 1) but never each other -->
        <geom group="3" contype="2" conaffinity="1" condim="3" friction="0.8 0.02 0.001"
              solref="0.008 1" solimp="0.99 0.999 0.001"/>
        <default class="wheel">
          <geom type="sphere" size="0.03" condim="3" friction="0.8 0.02 0.001"/>
        </default>
        <default class="magnet">
          <!-- arrays touch only steel (bit 2); contacts are detected 30 mm out (gap) so the
               adhesion actuator can pull across the air gap (MuJoCo >= 3.9 margin/gap) -->
          <geom type="box" size="0.09 0.045 0.004" contype="4" conaffinity="0" gap="0.03"
                friction="0.6 0.02 0.001"/>
        </default>
      </default>
      <default class="arm_pitch">
        <joint axis="0 1 0" range="-2.1 2.1" damping="2" armature="0.15" frictionloss="0.1"/>
        <position kp="1500" kv="40" forcerange="-45 45" ctrlrange="-2.1 2.1"/>
      </default>
      <default class="arm_yaw">
        <joint axis="0 0 1" range="-2.97 2.97" damping="2" armature="0.15" frictionloss="0.1"/>
        <position kp="800" kv="25" forcerange="-25 25" ctrlrange="-2.97 2.97"/>
      </default>
      <default class="wheel_drive">
        <joint axis="0 1 0" damping="0.01" armature="0.002"/>
        <intvelocity kp="30" kv="0.5" forcerange="-4 4" ctrlrange="-12 12" actrange="-1e6 1e6"/>
      </default>
      <default class="lift">
        <joint type="slide" axis="0 0 1" range="-0.002 0.012" damping="5" armature="0.1"/>
      </default>
      <site group="4" rgba="1 0.2 0.2 1" size="0.005"/>
    </default>
  </default>

  <worldbody>
    <body name="front_foot" childclass="ara" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0.07" mass="2.7" diaginertia="0.0127 0.0142 0.0181"/>
      <geom name="front_housing_visual" class="visual" size="0.105 0.095 0.056" pos="0 0 0.076"/>
      <geom name="front_housing" class="collision" type="box" size="0.105 0.095 0.056" pos="0 0 0.076"/>
      <geom name="front_pillar_visual" class="visual" type="cylinder" size="0.03 0.0815" pos="0 0 0.2135"/>
      <geom name="front_pillar" class="collision" type="capsule" size="0.03 0.06" pos="0 0 0.2135"/>
      <site name="front_imu" pos="0 0 0.07"/>
      <site name="front_foot_center" pos="0 0 0"/>
      <body name="camera_mount" pos="0.1 0 0.33">
        <inertial pos="0 0 0" mass="0.2" diaginertia="0.0004 0.0001 0.0004"/>
        <geom name="xtion_visual" class="visual" size="0.018 0.09 0.02" rgba="0.1 0.1 0.1 1"/>
        <!-- ASUS Xtion Pro Live: 58 x 45 deg, 640 x 480; looks forward, pitched 30 deg down -->
        <camera name="xtion" mode="fixed" fovy="45" resolution="640 480"
                xyaxes="0 -1 0 0.5 0 0.866025"/>
        <site name="xtion_optical" pos="0 0 0" xyaxes="0 -1 0 -0.5 0 -0.866025"/>
      </body>
      <body name="front_left_wheel" pos="0 0.08 0.03">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.00003 0.000045 0.00003"/>
        <joint name="front_left_wheel" class="wheel_drive"/>
        <geom name="front_left_wheel_visual" class="visual" type="cylinder" size="0.03 0.012" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
        <geom name="front_left_wheel" class="wheel"/>
      </body>
      <body name="front_right_wheel" pos="0 -0.08 0.03">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.00003 0.000045 0.00003"/>
        <joint name="front_right_wheel" class="wheel_drive"/>
        <geom name="front_right_wheel_visual" class="visual" type="cylinder" size="0.03 0.012" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
        <geom name="front_right_wheel" class="wheel"/>
      </body>
      <body name="front_array" pos="0 0 0.004">
        <inertial pos="0 0 0" mass="0.9" diaginertia="0.0006 0.0024 0.0029"/>
        <joint name="front_lift" class="lift"/>
        <geom name="front_array_visual" class="visual" size="0.09 0.045 0.004" rgba="0.7 0.1 0.1 1"/>
        <geom name="front_array" class="magnet"/>
        <!-- range sensor under the array (rangefinders measure along the site's +z) -->
        <site name="front_gap" pos="0 0 -0.0035" euler="3.14159 0 0"/>
      </body>
      <body name="link1" pos="0 0 0.295">
        <inertial pos="-0.04 0 0" mass="0.45" diaginertia="0.0006 0.0008 0.0008"/>
        <joint name="joint1" class="arm_yaw"/>
        <geom name="link1_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 -0.089 0 0"/>
        <geom name="link1" class="collision" type="capsule" size="0.028" fromto="-0.02 0 0 -0.07 0 0"/>
        <body name="link2" pos="-0.089 0 0">
          <inertial pos="-0.04 0 0" mass="0.5" diaginertia="0.0006 0.0008 0.0008"/>
          <joint name="joint2" class="arm_pitch"/>
          <geom name="link2_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 -0.085 0 0"/>
          <geom name="link2" class="collision" type="capsule" size="0.028" fromto="-0.02 0 0 -0.065 0 0"/>
          <body name="link3" pos="-0.085 0 0">
            <inertial pos="-0.076 0 0" mass="0.55" diaginertia="0.0006 0.0025 0.0025"/>
            <joint name="joint3" class="arm_yaw"/>
            <geom name="link3_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 -0.152 0 0"/>
            <geom name="link3" class="collision" type="capsule" size="0.028" fromto="-0.02 0 0 -0.132 0 0"/>
            <body name="link4" pos="-0.152 0 0">
              <inertial pos="-0.04 0 0" mass="0.5" diaginertia="0.0006 0.0008 0.0008"/>
              <joint name="joint4" class="arm_yaw"/>
              <geom name="link4_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 -0.085 0 0"/>
              <geom name="link4" class="collision" type="capsule" size="0.028" fromto="-0.02 0 0 -0.065 0 0"/>
              <body name="link5" pos="-0.085 0 0">
                <inertial pos="-0.04 0 0" mass="0.45" diaginertia="0.0006 0.0008 0.0008"/>
                <joint name="joint5" class="arm_pitch"/>
                <geom name="link5_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 -0.089 0 0"/>
                <geom name="link5" class="collision" type="capsule" size="0.028" fromto="-0.02 0 0 -0.07 0 0"/>
                <body name="link6" pos="-0.089 0 0">
                  <inertial pos="0 0 -0.05" mass="0.3" diaginertia="0.0004 0.0004 0.0002"/>
                  <joint name="joint6" class="arm_yaw"/>
                  <body name="rear_foot" pos="0 0 -0.295">
                    <inertial pos="0 0 0.07" mass="2.5" diaginertia="0.0120 0.0135 0.0172"/>
                    <geom name="rear_housing_visual" class="visual" size="0.105 0.095 0.056" pos="0 0 0.076"/>
                    <geom name="rear_housing" class="collision" type="box" size="0.105 0.095 0.056" pos="0 0 0.076"/>
                    <geom name="rear_pillar_visual" class="visual" type="cylinder" size="0.03 0.0815" pos="0 0 0.2135"/>
                    <geom name="rear_pillar" class="collision" type="capsule" size="0.03 0.06" pos="0 0 0.2135"/>
                    <site name="rear_imu" pos="0 0 0.07"/>
                    <site name="rear_foot_center" pos="0 0 0"/>
                    <body name="rear_left_wheel" pos="0 0.08 0.03">
                      <inertial pos="0 0 0" mass="0.1" diaginertia="0.00003 0.000045 0.00003"/>
                      <joint name="rear_left_wheel" class="wheel_drive"/>
                      <geom name="rear_left_wheel_visual" class="visual" type="cylinder" size="0.03 0.012" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
                      <geom name="rear_left_wheel" class="wheel"/>
                    </body>
                    <body name="rear_right_wheel" pos="0 -0.08 0.03">
                      <inertial pos="0 0 0" mass="0.1" diaginertia="0.00003 0.000045 0.00003"/>
                      <joint name="rear_right_wheel" class="wheel_drive"/>
                      <geom name="rear_right_wheel_visual" class="visual" type="cylinder" size="0.03 0.012" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
                      <geom name="rear_right_wheel" class="wheel"/>
                    </body>
                    <body name="rear_array" pos="0 0 0.004">
                      <inertial pos="0 0 0" mass="0.9" diaginertia="0.0006 0.0024 0.0029"/>
                      <joint name="rear_lift" class="lift"/>
                      <geom name="rear_array_visual" class="visual" size="0.09 0.045 0.004" rgba="0.7 0.1 0.1 1"/>
                      <geom name="rear_array" class="magnet"/>
                      <site name="rear_gap" pos="0 0 -0.0035" euler="3.14159 0 0"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the pillars are fixed to the housings: never test them against each other -->
    <exclude body1="front_foot" body2="link1"/>
    <exclude body1="link6" body2="rear_foot"/>
  </contact>

  <equality>
    <!-- The lifts are lead-screw driven and not back-drivable: each is a joint equality whose
         set-point (polycoef[0], the array's height above the wheel plane) the low level ramps
         between the magnet modes. -->
    <joint name="front_lift_hold" joint1="front_lift" polycoef="0.001 0 0 0 0"
           solref="0.008 1" solimp="0.995 0.999 0.001"/>
    <joint name="rear_lift_hold" joint1="rear_lift" polycoef="0.001 0 0 0 0"
           solref="0.008 1" solimp="0.995 0.999 0.001"/>
  </equality>

  <actuator>
    <position name="joint1" joint="joint1" class="arm_yaw"/>
    <position name="joint2" joint="joint2" class="arm_pitch"/>
    <position name="joint3" joint="joint3" class="arm_yaw"/>
    <position name="joint4" joint="joint4" class="arm_yaw"/>
    <position name="joint5" joint="joint5" class="arm_pitch"/>
    <position name="joint6" joint="joint6" class="arm_yaw"/>
    <intvelocity name="front_left_wheel" joint="front_left_wheel" class="wheel_drive"/>
    <intvelocity name="front_right_wheel" joint="front_right_wheel" class="wheel_drive"/>
    <intvelocity name="rear_left_wheel" joint="rear_left_wheel" class="wheel_drive"/>
    <intvelocity name="rear_right_wheel" joint="rear_right_wheel" class="wheel_drive"/>
    <!-- magnetic adhesion [N]: the twin sets it every physics step from the gap -->
    <adhesion name="front_magnet" body="front_array" ctrlrange="0 2000" gain="1"/>
    <adhesion name="rear_magnet" body="rear_array" ctrlrange="0 2000" gain="1"/>
  </actuator>

  <sensor>
    <jointpos name="joint1_pos" joint="joint1"/>
    <jointpos name="joint2_pos" joint="joint2"/>
    <jointpos name="joint3_pos" joint="joint3"/>
    <jointpos name="joint4_pos" joint="joint4"/>
    <jointpos name="joint5_pos" joint="joint5"/>
    <jointpos name="joint6_pos" joint="joint6"/>
    <jointvel name="joint1_vel" joint="joint1"/>
    <jointvel name="joint2_vel" joint="joint2"/>
    <jointvel name="joint3_vel" joint="joint3"/>
    <jointvel name="joint4_vel" joint="joint4"/>
    <jointvel name="joint5_vel" joint="joint5"/>
    <jointvel name="joint6_vel" joint="joint6"/>
    <jointpos name="front_left_wheel_enc" joint="front_left_wheel"/>
    <jointpos name="front_right_wheel_enc" joint="front_right_wheel"/>
    <jointpos name="rear_left_wheel_enc" joint="rear_left_wheel"/>
    <jointpos name="rear_right_wheel_enc" joint="rear_right_wheel"/>
    <jointvel name="front_left_wheel_vel" joint="front_left_wheel"/>
    <jointvel name="front_right_wheel_vel" joint="front_right_wheel"/>
    <jointvel name="rear_left_wheel_vel" joint="rear_left_wheel"/>
    <jointvel name="rear_right_wheel_vel" joint="rear_right_wheel"/>
    <framequat name="front_imu_quat" objtype="site" objname="front_imu"/>
    <gyro name="front_imu_gyro" site="front_imu"/>
    <accelerometer name="front_imu_accel" site="front_imu"/>
    <framequat name="rear_imu_quat" objtype="site" objname="rear_imu"/>
    <gyro name="rear_imu_gyro" site="rear_imu"/>
    <accelerometer name="rear_imu_accel" site="rear_imu"/>
    <rangefinder name="front_gap" site="front_gap" cutoff="0.1"/>
    <rangefinder name="rear_gap" site="rear_gap" cutoff="0.1"/>
    <jointpos name="front_lift_pos" joint="front_lift"/>
    <jointpos name="rear_lift_pos" joint="rear_lift"/>
    <contact name="front_array_force" body1="front_array" data="found force" reduce="netforce"/>
    <contact name="rear_array_force" body1="rear_array" data="found force" reduce="netforce"/>
    <!-- nearest steel under each array (arrays only collide with steel): with the range sensor
         under the array's centre it drives the magnet law (ara_sim/magnets.py) -->
    <contact name="front_array_steel" body1="front_array" data="found dist" reduce="mindist"/>
    <contact name="rear_array_steel" body1="rear_array" data="found dist" reduce="mindist"/>
  </sensor>

  <keyframe>
    <!-- mobile mode on a flat floor: both arrays untouched (1 mm), arm in its bridge pose -->
    <key name="home" qpos="0 0 0 1 0 0 0  0 0 0.001 0 0 0 0 0 0 0 0 0.001"/>
  </keyframe>
</mujoco>
