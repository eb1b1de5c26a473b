<!--
  humanoid21: a 21-DoF humanoid modelled on Phybot C1 (1.28 m, 30 kg), written from scratch
  for batched RL in MuJoCo-Warp. Primitive geoms only; no self-collision except the racket
  head pairs in scene.xml. See README.md for dimensions, masses, actuator sizes and the home pose.

  Frames: world z up, the robot faces +x, y points to its left. At qpos = 0 the legs are straight
  and the arms hang down. Every pitch joint turns about +y (positive = leg/arm/foot backward or
  down: hip extension, knee flexion, ankle plantarflexion, shoulder backward), except the elbow,
  which turns about -y so that positive elbow_pitch is flexion, like the knee. Roll joints turn
  about +x, yaw joints about +z, with the same axes on both sides (so roll and yaw change sign
  under left/right mirroring; robot_spec.MIRROR_SIGN).

  Actuators: one `position` actuator per joint (PD law tau = kp (q* - q) - kv qdot, Table I),
  torque clamped at the peak torque of the joint's actuator size (Table II), ctrl clamped to the
  joint range. armature = rotor inertia (kg cm^2) x 25^2 x 1e-4 (kg m^2).
    size   peak N m  armature kg m^2
    a12    12        0.00719 * 625e-4 = 4.49375e-4
    a96    96        0.0339  * 625e-4 = 2.11875e-3
    a136   136       0.0634  * 625e-4 = 3.9625e-3
    a244   244       0.1734  * 625e-4 = 1.08375e-2
-->
<mujoco model="humanoid21">
  <compiler angle="radian" autolimits="true"/>
  <!-- Kept here (not only in scene.xml) so that this file alone simulates the same way. -->
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal" solver="Newton"
          iterations="10" ls_iterations="20"/>

  <default>
    <default class="humanoid21">
      <!-- contype 1 / conaffinity 0: robot geoms never collide with each other, but collide
           with anything whose conaffinity has bit 0 (the floor); see scene.xml. -->
      <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
            rgba="0.75 0.75 0.8 1"/>
      <joint type="hinge" damping="0" frictionloss="0"/>
      <position forcelimited="true" inheritrange="1"/>
      <site group="3" rgba="1 0 0 1" size="0.01"/>

      <!-- Actuator sizes (Table II): each sets armature and the torque limit (peak torque);
           the joint kinds nested in it set axis, range and the PD gains of Table I
           (kp N m/rad, kv N m s/rad). -->
      <default class="a244">
        <joint armature="1.08375e-2"/>
        <position forcerange="-244 244"/>
        <default class="hip_pitch">
          <joint axis="0 1 0" range="-2.4 1.0"/>
          <position kp="100" kv="10"/>
        </default>
        <default class="knee">
          <joint axis="0 1 0" range="-0.05 2.4"/>
          <position kp="50" kv="10"/>
        </default>
      </default>
      <default class="a136">
        <joint armature="3.9625e-3"/>
        <position forcerange="-136 136"/>
        <default class="hip_roll">
          <joint axis="1 0 0"/>
          <position kp="100" kv="10"/>
        </default>
        <default class="hip_yaw">
          <joint axis="0 0 1" range="-1.2 1.2"/>
          <position kp="100" kv="10"/>
        </default>
        <default class="waist_yaw">
          <joint axis="0 0 1" range="-1.6 1.6"/>
          <position kp="100" kv="10"/>
        </default>
      </default>
      <default class="a96">
        <joint armature="2.11875e-3"/>
        <position forcerange="-96 96"/>
        <default class="ankle_pitch">
          <joint axis="0 1 0" range="-0.9 0.6"/>
          <position kp="50" kv="5"/>
        </default>
        <default class="shoulder_pitch">
          <joint axis="0 1 0" range="-3.1 1.5"/>
          <position kp="50" kv="10"/>
        </default>
        <default class="shoulder_roll">
          <joint axis="1 0 0"/>
          <position kp="50" kv="10"/>
        </default>
        <default class="elbow_pitch">
          <joint axis="0 -1 0" range="-0.2 2.4"/>
          <position kp="50" kv="10"/>
        </default>
      </default>
      <default class="a12">
        <joint armature="4.49375e-4"/>
        <position forcerange="-12 12"/>
        <default class="ankle_roll">
          <joint axis="1 0 0" range="-0.35 0.35"/>
          <position kp="5" kv="5"/>
        </default>
        <default class="shoulder_yaw">
          <joint axis="0 0 1" range="-2.6 2.6"/>
          <position kp="5" kv="5"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- qpos0: legs straight, soles on the floor (0.06 + 0.30 + 0.30 + 0.055 = 0.715) -->
    <body name="pelvis" pos="0 0 0.715" childclass="humanoid21">
      <freejoint name="floating_base"/>
      <!-- 2 hip_pitch motors (a244) + structure. -->
      <geom name="pelvis" type="box" size="0.065 0.11 0.06" mass="4.1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <!-- ===== left leg ===== -->
      <body name="left_hip_pitch_link" pos="0 0.085 -0.06">
        <joint name="left_hip_pitch" class="hip_pitch"/>
        <!-- carries the hip_roll motor (a136, 78 mm) along x -->
        <inertial pos="0 0 0" mass="1.1" diaginertia="0.0009 0.001 0.001"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" class="hip_roll" range="-0.5 1.5"/>
          <!-- carries the hip_yaw motor (a136) along z, above the thigh -->
          <inertial pos="0 0 -0.04" mass="1.1" diaginertia="0.001 0.001 0.0009"/>
          <body name="left_thigh_link">
            <joint name="left_hip_yaw" class="hip_yaw"/>
            <!-- thigh shell + knee motor (a244) -->
            <geom name="left_thigh" type="capsule" fromto="0 0 -0.04 0 0 -0.26" size="0.05" mass="2.1"/>
            <body name="left_shin_link" pos="0 0 -0.3">
              <joint name="left_knee" class="knee"/>
              <!-- shin + ankle motors (a96, a12), driven through a linkage in the real robot -->
              <geom name="left_shin" type="capsule" fromto="0 0 -0.03 0 0 -0.26" size="0.04" mass="1.4"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="left_ankle_pitch" class="ankle_pitch"/>
                <inertial pos="0 0 0" mass="0.15" diaginertia="5e-5 5e-5 5e-5"/>
                <body name="left_foot_link">
                  <joint name="left_ankle_roll" class="ankle_roll"/>
                  <!-- sole 0.21 x 0.09 m, bottom 0.055 m below the ankle axes -->
                  <geom name="left_foot" type="box" pos="0.025 0 -0.0375" size="0.105 0.045 0.0175" mass="0.6"/>
                  <site name="left_foot" pos="0.025 0 -0.055"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ===== right leg ===== -->
      <body name="right_hip_pitch_link" pos="0 -0.085 -0.06">
        <joint name="right_hip_pitch" class="hip_pitch"/>
        <inertial pos="0 0 0" mass="1.1" diaginertia="0.0009 0.001 0.001"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" class="hip_roll" range="-1.5 0.5"/>
          <inertial pos="0 0 -0.04" mass="1.1" diaginertia="0.001 0.001 0.0009"/>
          <body name="right_thigh_link">
            <joint name="right_hip_yaw" class="hip_yaw"/>
            <geom name="right_thigh" type="capsule" fromto="0 0 -0.04 0 0 -0.26" size="0.05" mass="2.1"/>
            <body name="right_shin_link" pos="0 0 -0.3">
              <joint name="right_knee" class="knee"/>
              <geom name="right_shin" type="capsule" fromto="0 0 -0.03 0 0 -0.26" size="0.04" mass="1.4"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="right_ankle_pitch" class="ankle_pitch"/>
                <inertial pos="0 0 0" mass="0.15" diaginertia="5e-5 5e-5 5e-5"/>
                <body name="right_foot_link">
                  <joint name="right_ankle_roll" class="ankle_roll"/>
                  <geom name="right_foot" type="box" pos="0.025 0 -0.0375" size="0.105 0.045 0.0175" mass="0.6"/>
                  <site name="right_foot" pos="0.025 0 -0.055"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ===== upper body ===== -->
      <body name="torso" pos="0 0 0.09">
        <joint name="waist_yaw" class="waist_yaw"/>
        <!-- battery, computer, 2 shoulder_pitch motors (a96) -->
        <geom name="torso" type="box" pos="0 0 0.15" size="0.075 0.11 0.15" mass="7.0"/>
        <geom name="head" type="sphere" pos="0 0 0.42" size="0.09" mass="0.9"/>

        <!-- left arm -->
        <body name="left_shoulder_pitch_link" pos="0 0.15 0.27">
          <joint name="left_shoulder_pitch" class="shoulder_pitch"/>
          <!-- carries the shoulder_roll motor (a96, 68 mm) along x -->
          <inertial pos="0 0.02 0" mass="0.6" diaginertia="0.00035 0.0005 0.0005"/>
          <body name="left_shoulder_roll_link">
            <joint name="left_shoulder_roll" class="shoulder_roll" range="-0.5 2.6"/>
            <!-- carries the shoulder_yaw motor (a12, 47 mm) along z -->
            <inertial pos="0 0 -0.04" mass="0.4" diaginertia="0.00025 0.00025 0.00011"/>
            <body name="left_upper_arm_link">
              <joint name="left_shoulder_yaw" class="shoulder_yaw"/>
              <!-- upper arm shell + elbow motor (a96) -->
              <geom name="left_upper_arm" type="capsule" fromto="0 0 -0.03 0 0 -0.18" size="0.035" mass="1.0"/>
              <body name="left_forearm_link" pos="0 0 -0.21">
                <joint name="left_elbow_pitch" class="elbow_pitch"/>
                <!-- forearm + hand; the hand centre is at z = -0.20 -->
                <geom name="left_forearm" type="capsule" fromto="0 0 -0.02 0 0 -0.2" size="0.03" mass="0.5"/>
              </body>
            </body>
          </body>
        </body>

        <!-- right arm (racket) -->
        <body name="right_shoulder_pitch_link" pos="0 -0.15 0.27">
          <joint name="right_shoulder_pitch" class="shoulder_pitch"/>
          <inertial pos="0 -0.02 0" mass="0.6" diaginertia="0.00035 0.0005 0.0005"/>
          <body name="right_shoulder_roll_link">
            <joint name="right_shoulder_roll" class="shoulder_roll" range="-2.6 0.5"/>
            <inertial pos="0 0 -0.04" mass="0.4" diaginertia="0.00025 0.00025 0.00011"/>
            <body name="right_upper_arm_link">
              <joint name="right_shoulder_yaw" class="shoulder_yaw"/>
              <geom name="right_upper_arm" type="capsule" fromto="0 0 -0.03 0 0 -0.18" size="0.035" mass="1.0"/>
              <body name="right_forearm_link" pos="0 0 -0.21">
                <joint name="right_elbow_pitch" class="elbow_pitch"/>
                <geom name="right_forearm" type="capsule" fromto="0 0 -0.02 0 0 -0.2" size="0.03" mass="0.5"/>
                <!--
                  Racket, welded in the hand (no joint). Racket frame: origin at the grip point
                  (hand centre), x along the shaft from handle to head, z = face normal.
                  Mount v2 (session 3): the v1 mount (shaft perpendicular to the forearm, turned
                  0.5 rad from the elbow's flexion plane toward the body, face normal along the
                  forearm: xyaxes "0.8776 0.4794 0 0.4794 -0.8776 0") turned at the grip by
                  -25 deg about its own y-axis (a fixed wrist cock: the shaft leans 25 deg back
                  toward the elbow) and then by -15 deg about its shaft. Why: with v1 only ~47 %
                  of the dataset's hit targets (position and face normal n*, mostly upward) are
                  kinematically reachable with every joint inside 90 % of its range; with v2 98 %
                  (tools/reach_study.py; the command and the table are in README.md,
                  "Racket mount").
                  Forearm frame: x = (0.7954, 0.4345, -0.4226), z = (-0.2342, -0.4228, -0.8754).
                  0.67 m long: butt at x = -0.08, throat at 0.36, head centre at 0.475, tip at 0.59.
                -->
                <body name="racket" pos="0 0 -0.2" xyaxes="0.795373 0.434483 -0.422618 0.559056 -0.795257 0.234570">
                  <!-- 0.1 kg, balance point 0.30 m from the butt; swing inertia ~ a real racket -->
                  <inertial pos="0.22 0 0" mass="0.1" diaginertia="0.00025 0.0055 0.0057"/>
                  <geom name="racket_handle" type="capsule" fromto="-0.066 0 0 0.12 0 0" size="0.014"
                        rgba="0.15 0.15 0.15 1"/>
                  <geom name="racket_shaft" type="capsule" fromto="0.12 0 0 0.36 0 0" size="0.005"
                        rgba="0.15 0.15 0.15 1"/>
                  <!-- oval head 0.23 x 0.20 m, 16 mm thick -->
                  <geom name="racket_head" type="ellipsoid" pos="0.475 0 0" size="0.115 0.1 0.008"
                        rgba="0.9 0.3 0.2 0.6"/>
                  <site name="racket_center" pos="0.475 0 0" size="0.012"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch"/>
    <position name="left_hip_roll" joint="left_hip_roll" class="hip_roll"/>
    <position name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" class="ankle_pitch"/>
    <position name="left_ankle_roll" joint="left_ankle_roll" class="ankle_roll"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch"/>
    <position name="right_hip_roll" joint="right_hip_roll" class="hip_roll"/>
    <position name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" class="ankle_pitch"/>
    <position name="right_ankle_roll" joint="right_ankle_roll" class="ankle_roll"/>
    <position name="waist_yaw" joint="waist_yaw" class="waist_yaw"/>
    <position name="left_shoulder_pitch" joint="left_shoulder_pitch" class="shoulder_pitch"/>
    <position name="left_shoulder_roll" joint="left_shoulder_roll" class="shoulder_roll"/>
    <position name="left_shoulder_yaw" joint="left_shoulder_yaw" class="shoulder_yaw"/>
    <position name="left_elbow_pitch" joint="left_elbow_pitch" class="elbow_pitch"/>
    <position name="right_shoulder_pitch" joint="right_shoulder_pitch" class="shoulder_pitch"/>
    <position name="right_shoulder_roll" joint="right_shoulder_roll" class="shoulder_roll"/>
    <position name="right_shoulder_yaw" joint="right_shoulder_yaw" class="shoulder_yaw"/>
    <position name="right_elbow_pitch" joint="right_elbow_pitch" class="elbow_pitch"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <velocimeter name="imu_vel" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <framepos name="racket_pos" objtype="site" objname="racket_center"/>
    <framequat name="racket_quat" objtype="site" objname="racket_center"/>
    <framelinvel name="racket_linvel" objtype="site" objname="racket_center"/>
    <framepos name="left_foot_pos" objtype="site" objname="left_foot"/>
    <framepos name="right_foot_pos" objtype="site" objname="right_foot"/>
    <framequat name="left_foot_quat" objtype="site" objname="left_foot"/>
    <framequat name="right_foot_quat" objtype="site" objname="right_foot"/>
    <framelinvel name="left_foot_linvel" objtype="site" objname="left_foot"/>
    <framelinvel name="right_foot_linvel" objtype="site" objname="right_foot"/>
    <subtreelinvel name="com_linvel" body="pelvis"/>
  </sensor>

  <!-- Ready stance. ctrl = the home joint targets (actuator order = joint order): knees bent
       0.5 rad, feet flat under the hips (0.17 m apart), racket held up in front of the right
       shoulder. qpos = the static equilibrium of the PD law at those targets on the floor in
       scene.xml (joints sagged by gravity, knee +0.16 rad, ankle -0.15 rad; soles 0.6 mm into the
       floor; pelvis facing +x above the origin), so a reset starts at rest with no transient.
       Regenerate qpos with the snippet in README.md after changing masses, geometry or gains. -->
  <keyframe>
    <key name="home"
         qpos="0 0 0.680507418 0.999994526 -0.00045463693 -0.00327746679 -1.4900656e-06
               -0.25849014 -0.00163677141 0.000422374384 0.663250335 -0.397364409 0.00258368461
               -0.258616752 -0.00160979613 0.000415176966 0.661972579 -0.395970102 0.00255591703
               -2.54116085e-06
               -0.182420396 0.238346881 -0.0196893158 0.890746499
               -0.126934161 -0.334796034 -0.0432946546 1.2840426"
         ctrl="-0.25 0 0 0.5 -0.25 0  -0.25 0 0 0.5 -0.25 0
               0
               -0.2 0.25 0 0.9  -0.15 -0.35 -0.1 1.3"/>
  </keyframe>
</mujoco>
