<!--
  The scene the simulator loads: humanoid21 on a flat floor.
  Collision bits: robot geoms contype 1 / conaffinity 0 (never robot-robot), the floor
  contype 1 / conaffinity 1, so every robot geom can hit the floor and falls are seen.
  Robot-robot contacts exist only for the explicit racket-head pairs below.
  The contact sensors live here because they name the floor.
-->
<mujoco model="humanoid21_scene">
  <include file="humanoid21.xml"/>

  <!-- Same as in humanoid21.xml; repeated so that this file states the simulation settings. -->
  <option timestep="0.002" integrator="implicitfast"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-15"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.2 0.3 0.4" rgb2="0.25 0.35 0.45" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"/>
  </worldbody>

  <contact>
    <!-- The racket head striking the robot's own body (the collision penalty sees these). -->
    <pair name="racket_head_torso" geom1="racket_head" geom2="torso"/>
    <pair name="racket_head_head" geom1="racket_head" geom2="head"/>
    <pair name="racket_head_pelvis" geom1="racket_head" geom2="pelvis"/>
    <pair name="racket_head_left_thigh" geom1="racket_head" geom2="left_thigh"/>
    <pair name="racket_head_right_thigh" geom1="racket_head" geom2="right_thigh"/>
  </contact>

  <sensor>
    <!-- Foot-floor contact: found = number of contacts, force = net force (3), world frame,
         exerted by the foot on the floor (standing: z is about -m g / 2 per foot). -->
    <contact name="left_foot_contact" body1="left_foot_link" geom2="floor"
             data="found force" reduce="netforce" num="1"/>
    <contact name="right_foot_contact" body1="right_foot_link" geom2="floor"
             data="found force" reduce="netforce" num="1"/>
    <!-- Undesired contacts of the upper body: any contact of a geom in the torso subtree
         (torso, head, both arms, racket) with anything: the floor (a fall) or the robot's own
         body (the racket-head pairs above). Zero in a normal stance. -->
    <contact name="collision_contact" subtree1="torso"
             data="found force" reduce="netforce" num="1"/>
    <!-- Shin/knee on the floor (kneeling, a fall on the legs). -->
    <contact name="left_knee_contact" body1="left_shin_link" geom2="floor"
             data="found force" reduce="netforce" num="1"/>
    <contact name="right_knee_contact" body1="right_shin_link" geom2="floor"
             data="found force" reduce="netforce" num="1"/>
  </sensor>
</mujoco>
