<!--
  The Event C field: floor block, goal, ball, three goalies, camera, and the TX90L (arm.xml).
  Figures are those of the original game (metres, x toward the goal, z up).

  Ball contacts are explicit <pair>s, so that each surface pair carries the effective
  restitution and friction of the original simulator; batter/world/contacts.py writes those
  values into the compiled model, so noise presets can change them without editing XML.
  Goalies are mocap bodies: kinematic, moved by the game, no physics of their own.
-->
<mujoco model="event_c">
  <include file="arm.xml"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <visual>
    <quality shadowsize="0"/>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.32 0.5 0.32" rgb2="0.36 0.55 0.36" width="64" height="64"/>
    <material name="floor" texture="grid" texrepeat="8 4" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="box" size="4 2 0.05" pos="0 0 -0.05" material="floor" contype="1" conaffinity="1"/>
    <geom name="post_right" type="box" size="0.025 0.025 0.5" pos="3.275 -1.075 0.5" rgba="0.4 0.3 0.2 1" contype="1" conaffinity="1"/>
    <geom name="post_left" type="box" size="0.025 0.025 0.5" pos="3.275 1.125 0.5" rgba="0.4 0.3 0.2 1" contype="1" conaffinity="1"/>
    <geom name="crossbar" type="box" size="0.025 1.125 0.025" pos="3.275 0.025 1.025" rgba="0.4 0.3 0.2 1" contype="1" conaffinity="1"/>
    <site name="scoring_box" type="box" size="0.25 1 0.5" pos="3.5 0 0.5" rgba="0.4 0.3 0.2 0.15"/>
    <camera name="blob_camera" pos="-1.5 -0.5 0.25" xyaxes="0 -1 0 0 0 1" fovy="73.74"/>
    <camera name="overview" pos="-2.6 -3.2 2.6" xyaxes="0.78 -0.62 0 0.33 0.42 0.85" fovy="50"/>
    <camera name="top" pos="0.5 0 7.5" xyaxes="1 0 0 0 1 0" fovy="60"/>
    <body name="ball" pos="-1 -0.5 0.15">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="0.075" mass="0.4" rgba="1 0 0 1" contype="0" conaffinity="0"/>
    </body>
    <body name="goalie1" mocap="true" pos="2.0 -0.5 0.03">
      <geom name="goalie1" type="box" size="0.025 0.25 0.2" pos="0.025 0.25 0.2" rgba="1 0.5 0 1" contype="0" conaffinity="0"/>
    </body>
    <body name="goalie2" mocap="true" pos="2.5 -0.25 0.03">
      <geom name="goalie2" type="box" size="0.025 0.25 0.2" pos="0.025 0.25 0.2" rgba="1 1 0 1" contype="0" conaffinity="0"/>
    </body>
    <body name="goalie3" mocap="true" pos="3.0 0.5 0.03">
      <geom name="goalie3" type="box" size="0.025 0.25 0.2" pos="0.025 0.25 0.2" rgba="0.5 1 0 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair name="ball_floor" geom1="ball" geom2="floor"/>
    <pair name="ball_bat" geom1="ball" geom2="bat"/>
    <pair name="ball_link1" geom1="ball" geom2="link1"/>
    <pair name="ball_link2" geom1="ball" geom2="link2"/>
    <pair name="ball_link3" geom1="ball" geom2="link3"/>
    <pair name="ball_link4" geom1="ball" geom2="link4"/>
    <pair name="ball_link5" geom1="ball" geom2="link5"/>
    <pair name="ball_goalie1" geom1="ball" geom2="goalie1"/>
    <pair name="ball_goalie2" geom1="ball" geom2="goalie2"/>
    <pair name="ball_goalie3" geom1="ball" geom2="goalie3"/>
    <pair name="ball_post_right" geom1="ball" geom2="post_right"/>
    <pair name="ball_post_left" geom1="ball" geom2="post_left"/>
    <pair name="ball_crossbar" geom1="ball" geom2="crossbar"/>
  </contact>
  <sensor>
    <!-- Contact flags the referee reads every physics step, computed in C. -->
    <contact name="ball_robot" geom1="ball" subtree2="link1" num="1" data="found"/>
    <contact name="ball_goalie1" geom1="ball" geom2="goalie1" num="1" data="found"/>
    <contact name="ball_goalie2" geom1="ball" geom2="goalie2" num="1" data="found"/>
    <contact name="ball_goalie3" geom1="ball" geom2="goalie3" num="1" data="found"/>
    <contact name="ball_post_right" geom1="ball" geom2="post_right" num="1" data="found"/>
    <contact name="ball_post_left" geom1="ball" geom2="post_left" num="1" data="found"/>
    <contact name="ball_crossbar" geom1="ball" geom2="crossbar" num="1" data="found"/>
    <contact name="robot_floor" subtree1="link1" geom2="floor" num="1" data="found"/>
    <contact name="robot_post_right" subtree1="link1" geom2="post_right" num="1" data="found"/>
    <contact name="robot_post_left" subtree1="link1" geom2="post_left" num="1" data="found"/>
    <contact name="robot_crossbar" subtree1="link1" geom2="crossbar" num="1" data="found"/>
  </sensor>
  <actuator>
    <!-- PD servo with velocity feedforward: ctrl = q_des + (kv/kp) qd_des gives
         kp (q_des - q) + kv (qd_des - qd). Torque limits as forcerange. -->
    <position name="j1" joint="j1" kp="40000" kv="1000" forcerange="-800 800"/>
    <position name="j2" joint="j2" kp="50000" kv="2000" forcerange="-600 600"/>
    <position name="j3" joint="j3" kp="20000" kv="700" forcerange="-400 400"/>
    <position name="j4" joint="j4" kp="10000" kv="400" forcerange="-100 100"/>
    <position name="j5" joint="j5" kp="2000" kv="50" forcerange="-50 50"/>
    <position name="j6" joint="j6" kp="200" kv="10" forcerange="-10 10"/>
  </actuator>
</mujoco>
