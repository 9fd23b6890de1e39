<!--
  Franka Emika Panda with its hand, for the GLIDE MuJoCo backend (see README.md beside it).

  Kinematics: Franka's published modified Denavit-Hartenberg parameters (a, d, alpha), the
  flange 0.107 m past joint 7, the hand turned -45 deg about the flange axis, the fingers
  0.0584 m below the flange, the tool point 0.105 m below it (the point the targets give).
  Joint, torque and finger limits are the datasheet's. Links are capsules through the joint
  housings, the hand and fingers boxes: contact shapes, no meshes.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10">
    <!-- several contact points between convex shapes (a cylinder standing on its base) -->
    <flag multiccd="enable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="0"/>
  </visual>

  <default>
    <default class="panda">
      <joint armature="0.1" damping="1"/>
      <!-- the arm touches objects and the table, never itself -->
      <geom contype="2" conaffinity="1" group="2" rgba="0.95 0.95 0.95 1" density="0"/>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0.01" damping="2"/>
        <!-- rubber-like pads: sliding, torsional and rolling friction (condim 6) -->
        <geom type="box" condim="6" friction="1.2 0.02 0.0002" solref="0.004 1"
              solimp="0.95 0.99 0.001" priority="1" rgba="0.25 0.25 0.25 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link0" childclass="panda">
      <geom name="base" type="cylinder" size="0.09 0.07" pos="-0.04 0 0.07" mass="0.63"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom type="capsule" fromto="0 0 -0.19 0 0 -0.05" size="0.06" mass="3.5"/>
        <geom type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06" mass="1.47"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom type="capsule" fromto="0 0 0 0 -0.17 0" size="0.06" mass="0.65"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom type="capsule" fromto="0 0 -0.15 0 0 -0.03" size="0.06" mass="2.2"/>
            <geom type="capsule" fromto="0 0 0 0.0825 0 0" size="0.055" mass="1.03"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom type="capsule" fromto="0 0 -0.055 0 0 0.055" size="0.055" mass="1.6"/>
              <geom type="capsule" fromto="0 0 0 -0.0825 0.09 0" size="0.055" mass="1.99"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0"
                    gravcomp="1">
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom type="capsule" fromto="0 0 -0.25 0 0 -0.11" size="0.05" mass="0.7"/>
                <geom type="capsule" fromto="0 0.07 -0.11 0 0.07 -0.02" size="0.04" mass="0.53"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom type="capsule" fromto="0 0 -0.045 0 0 0.01" size="0.055" mass="0.9"/>
                  <geom type="capsule" fromto="0 0 0 0.088 0 0" size="0.045" mass="0.77"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0"
                        gravcomp="1">
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom type="cylinder" size="0.045 0.04" pos="0 0 0.06" mass="0.74"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343"
                          gravcomp="1">
                      <geom name="hand" type="box" size="0.025 0.1 0.026" pos="0 0 0.03"
                            mass="0.73"/>
                      <site name="tool" pos="0 0 0.105" size="0.004" group="3"/>
                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <joint name="finger1" class="finger"/>
                        <geom name="left_pad" class="finger" size="0.01 0.008 0.0245"
                              pos="0 0.008 0.03" mass="0.015"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1" gravcomp="1">
                        <joint name="finger2" class="finger"/>
                        <geom name="right_pad" class="finger" size="0.01 0.008 0.0245"
                              pos="0 0.008 0.03" mass="0.015"/>
                      </body>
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

  <!-- the hand's rack: the fingers move together -->
  <tendon>
    <fixed name="grip">
      <joint joint="finger1" coef="0.5"/>
      <joint joint="finger2" coef="0.5"/>
    </fixed>
  </tendon>
  <equality>
    <joint joint1="finger1" joint2="finger2" solref="0.005 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <!-- joint position servos (N m per rad, N m s per rad), inside the Panda's torque limits -->
    <position name="joint1" joint="joint1" kp="4500" kv="450" forcerange="-87 87"/>
    <position name="joint2" joint="joint2" kp="4500" kv="450" forcerange="-87 87"/>
    <position name="joint3" joint="joint3" kp="3500" kv="350" forcerange="-87 87"/>
    <position name="joint4" joint="joint4" kp="3500" kv="350" forcerange="-87 87"/>
    <position name="joint5" joint="joint5" kp="2000" kv="200" forcerange="-12 12"/>
    <position name="joint6" joint="joint6" kp="2000" kv="200" forcerange="-12 12"/>
    <position name="joint7" joint="joint7" kp="2000" kv="200" forcerange="-12 12"/>
    <!-- the gripper: a force-limited position servo on the mean finger travel (m); the
         backend sets the force limit, which is the grip force -->
    <position name="gripper" tendon="grip" kp="4000" kv="40" ctrlrange="0 0.04"
              forcerange="-140 140"/>
  </actuator>
</mujoco>
