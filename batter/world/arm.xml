<!--
  Staubli TX90L with the batting paddle, as one body tree.

  Frames follow the kinematics table of the original game: each link's body sits at the
  table's translation t in its parent, with xyaxes = the first two columns of the table's
  rotation R, and its joint turns about its own local z. Joint angles therefore mean here
  exactly what they mean in the original configurations.

  This file holds the arm alone so that Pinocchio (which reads only the first body tree
  and knows no <include>) loads the very arm that MuJoCo simulates. The scene includes it.
  Inertias are solid-rod approximations around each link's segment, with the table's masses;
  joint damping and frictionloss are the original's viscous and dry joint friction.
  The wrist joints carry armature (reflected rotor inertia) of 0.2, 0.1 and 0.02 kg m^2, that is
  2 ms x their torque limit: a full-torque step then changes their speed by at most 1 rad/s.
  Without it the paddle link's own 1.3e-4 kg m^2 about joint 6 makes the saturated servo flip
  the joint's velocity sign every step (a numerical limit cycle), and the wrist freezes.
-->
<mujoco model="tx90l">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" limited="true"/>
      <geom type="capsule" contype="2" conaffinity="1" rgba="0.85 0.85 0.8 1" group="1"/>
    </default>
  </default>
  <worldbody>
    <body name="link0" pos="-1 0.5 0">
      <inertial pos="0 0 0.1" mass="20" diaginertia="0.2 0.2 0.15"/>
      <geom name="base" type="cylinder" size="0.13 0.11" pos="0 0 0.11" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="-0.0248 0 0.242" xyaxes="0 -1 0 1 0 0">
        <joint name="j1" class="arm" damping="100" frictionloss="5" range="-3.12414 3.12414"/>
        <inertial pos="-0.08 0.025 0.115" mass="10" diaginertia="0.08 0.08 0.06"/>
        <geom name="link1" class="arm" size="0.1" fromto="0 0 -0.05 -0.16 0.05 0.23"/>
        <body name="link2" pos="-0.16 0.05 0.23" xyaxes="0 1 0 0 0 -1">
          <joint name="j2" class="arm" damping="100" frictionloss="5" range="-2.57436 2.26893"/>
          <inertial pos="0 -0.25 0" mass="10" diaginertia="0.22 0.03 0.22"/>
          <geom name="link2" class="arm" size="0.075" fromto="0 0 0 -0.0001 -0.5 0"/>
          <body name="link3" pos="-0.0001 -0.5 0" xyaxes="1 0 0 0 -1 0">
            <joint name="j3" class="arm" damping="70" frictionloss="3" range="-2.53073 2.53073"/>
            <inertial pos="0 0.078 0.055" mass="5" diaginertia="0.02 0.02 0.02"/>
            <geom name="link3" class="arm" size="0.065" fromto="0 0 0 -0.0002 0.156 0.11"/>
            <body name="link4" pos="-0.0002 0.156 0.11" xyaxes="1 0 0 0 0 -1">
              <joint name="j4" class="arm" armature="0.2" damping="40" frictionloss="1" range="-3.12414 3.12414"/>
              <inertial pos="0 0.015 0.2" mass="5" diaginertia="0.07 0.07 0.006"/>
              <geom name="link4" class="arm" size="0.05" fromto="0 0 0.05 0.0008 0.0305 0.3952"/>
              <body name="link5" pos="0.0008 0.0305 0.3952" xyaxes="1 0 0 0 0 1">
                <joint name="j5" class="arm" armature="0.1" damping="5" frictionloss="0.1" range="-2.44346 2.00713"/>
                <inertial pos="0 0.07 0.015" mass="1" diaginertia="0.0025 0.001 0.0025"/>
                <geom name="link5" class="arm" size="0.04" fromto="0 0 0 0 0.1 0.0305"/>
                <body name="link6" pos="0 0.145 0.0305" xyaxes="1 0 0 0 0 -1">
                  <joint name="j6" class="arm" armature="0.02" damping="2" frictionloss="0.05" range="-3.12414 3.12414"/>
                  <inertial pos="0 0 0.122" mass="0.1" diaginertia="0.00062 0.0005 0.000128"/>
                  <geom name="bat" type="box" size="0.0153 0.0595 0.12195" pos="0 0 0.12195" contype="2" conaffinity="1" rgba="0.55 0.35 0.15 1" group="1"/>
                  <site name="flange" pos="0 0 0" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
