<!-- Franka Research 3 with Franka Hand, written by sfp_ros from the published figures in
     shared/fr3_facts.md (modified DH, joint limits, masses, gains). Primitive geometry only.
     Body frames are the DH frames, so pinocchio and the DH table agree with MuJoCo. -->
<mujoco model="fr3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <default class="fr3">
      <joint damping="0.21"/>
      <geom type="capsule" contype="2" conaffinity="1" rgba="0.92 0.92 0.95 1" group="1"/>
      <default class="finger">
        <geom type="box" friction="1.5 0.05 0.001" solimp="0.95 0.99 0.001" solref="0.004 1" rgba="0.2 0.2 0.2 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="fr3_link0" childclass="fr3">
      <inertial pos="0 0 0.08" mass="2.3966" diaginertia="0.012 0.012 0.01"/>
      <geom type="cylinder" size="0.09 0.06" pos="0 0 0.06"/>
      <geom fromto="0 0 0.1 0 0 0.26" size="0.065"/>
      <body name="fr3_link1" pos="0 0 0.33300000000000002" quat="1 0 0 0" gravcomp="1">
        <inertial pos="0 0 0" mass="2.92747" diaginertia="0.0074943 0.0074943 0.0074943"/>
        <joint name="fr3_joint1" axis="0 0 1" range="-2.7437 2.7437" armature="0.195" frictionloss="1.137" actuatorfrcrange="-87.0 87.0"/>
        <geom type="sphere" size="0.065"/>
        <body name="fr3_link2" pos="0 0 0" quat="0.70710678118654757 -0.70710678118654746 0 0" gravcomp="1">
          <inertial pos="0 -0.158 9.675e-18" mass="2.93554" diaginertia="0.007515 0.007515 0.007515"/>
          <joint name="fr3_joint2" axis="0 0 1" range="-1.7837 1.7837" armature="0.195" frictionloss="1.137" actuatorfrcrange="-87.0 87.0"/>
          <geom fromto="0 0 0 0 -0.316 1.93494e-17" size="0.065"/>
          <body name="fr3_link3" pos="0 -0.316 0" quat="0.70710678118654757 0.70710678118654746 0 0" gravcomp="1">
            <inertial pos="0.04125 -0 0" mass="2.2449" diaginertia="0.0057469 0.0057469 0.0057469"/>
            <joint name="fr3_joint3" axis="0 0 1" range="-2.9007 2.9007" armature="0.195" frictionloss="1.137" actuatorfrcrange="-87.0 87.0"/>
            <geom fromto="0 0 0 0.0825 -0 0" size="0.06"/>
            <body name="fr3_link4" pos="0.082500000000000004 0 0" quat="0.70710678118654757 0.70710678118654746 0 0" gravcomp="1">
              <inertial pos="-0.04125 0.192 1.176e-17" mass="2.6156" diaginertia="0.0066959 0.0066959 0.0066959"/>
              <joint name="fr3_joint4" axis="0 0 1" range="-3.0421 -0.1518" armature="0.195" frictionloss="1.137" actuatorfrcrange="-87.0 87.0"/>
              <geom fromto="0 0 0 -0.0825 0.384 2.35132e-17" size="0.06"/>
              <body name="fr3_link5" pos="-0.082500000000000004 0.38400000000000001 0" quat="0.70710678118654757 -0.70710678118654746 0 0" gravcomp="1">
                <inertial pos="0 -0 0" mass="2.32712" diaginertia="0.0059574 0.0059574 0.0059574"/>
                <joint name="fr3_joint5" axis="0 0 1" range="-2.8065 2.8065" armature="0.074" frictionloss="0.763" actuatorfrcrange="-12.0 12.0"/>
                <geom type="sphere" size="0.055"/>
                <body name="fr3_link6" pos="0 0 0" quat="0.70710678118654757 0.70710678118654746 0 0" gravcomp="1">
                  <inertial pos="0.044 -0 0" mass="1.81704" diaginertia="0.0046516 0.0046516 0.0046516"/>
                  <joint name="fr3_joint6" axis="0 0 1" range="0.5445 4.5169" armature="0.074" frictionloss="0.44" actuatorfrcrange="-12.0 12.0"/>
                  <geom fromto="0 0 0 0.088 -0 0" size="0.05"/>
                  <body name="fr3_link7" pos="0.087999999999999995 0 0" quat="0.70710678118654757 0.70710678118654746 0 0" gravcomp="1">
                    <inertial pos="0 0 0.0535" mass="0.627143" diaginertia="0.0016055 0.0016055 0.0016055"/>
                    <joint name="fr3_joint7" axis="0 0 1" range="-3.0159 3.0159" armature="0.074" frictionloss="0.248" actuatorfrcrange="-12.0 12.0"/>
                    <geom fromto="0 0 0 0 0 0.107" size="0.045"/>
                    <body name="fr3_link8" pos="0 0 0.107">
                      <body name="fr3_hand" quat="0.92387953251128674 0 0 -0.38268343236508978" gravcomp="1">
                        <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.0025 0.0006 0.0023"/>
                        <geom type="box" size="0.025 0.1 0.03" pos="0 0 0.03" rgba="0.92 0.92 0.95 1"/>
                        <!-- TCP as a body, not a site: pinocchio 4.1 places MJCF sites relative to the joint -->
                        <body name="fr3_tcp" pos="0 0 0.1034">
                          <site name="tcp" size="0.005" rgba="1 0 0 1" group="3"/>
                        </body>
                        <!-- a D405 on the hand's side, looking past the fingers (tilted 14 deg to their axis) -->
                        <camera name="wrist" pos="0.06 0 0.04" xyaxes="0 -1 0 -0.970 0 -0.243" fovy="58"/>
                        <body name="fr3_leftfinger" pos="0 0 0.0584" gravcomp="1">
                          <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2.4e-6 2.4e-6 1e-6"/>
                          <joint name="fr3_finger_joint1" type="slide" axis="0 1 0" range="0 0.04" damping="5" armature="0.1"/>
                          <geom class="finger" size="0.01 0.006 0.025" pos="0 0.008 0.045"/>
                        </body>
                        <body name="fr3_rightfinger" pos="0 0 0.0584" gravcomp="1">
                          <inertial pos="0 -0.01 0.03" mass="0.015" diaginertia="2.4e-6 2.4e-6 1e-6"/>
                          <joint name="fr3_finger_joint2" type="slide" axis="0 -1 0" range="0 0.04" damping="5" armature="0.1"/>
                          <geom class="finger" size="0.01 0.006 0.025" pos="0 -0.008 0.045"/>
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
    </body>
  </worldbody>
  <equality>
    <joint joint1="fr3_finger_joint1" joint2="fr3_finger_joint2" polycoef="0 1 0 0 0" solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>
  <contact>
    <exclude body1="fr3_hand" body2="fr3_leftfinger"/>
    <exclude body1="fr3_hand" body2="fr3_rightfinger"/>
  </contact>
  <actuator>
    <position name="fr3_actuator1" joint="fr3_joint1" kp="4500" kv="450" ctrlrange="-2.7437 2.7437" forcerange="-87.0 87.0"/>
    <position name="fr3_actuator2" joint="fr3_joint2" kp="4500" kv="450" ctrlrange="-1.7837 1.7837" forcerange="-87.0 87.0"/>
    <position name="fr3_actuator3" joint="fr3_joint3" kp="3500" kv="350" ctrlrange="-2.9007 2.9007" forcerange="-87.0 87.0"/>
    <position name="fr3_actuator4" joint="fr3_joint4" kp="3500" kv="350" ctrlrange="-3.0421 -0.1518" forcerange="-87.0 87.0"/>
    <position name="fr3_actuator5" joint="fr3_joint5" kp="2000" kv="200" ctrlrange="-2.8065 2.8065" forcerange="-12.0 12.0"/>
    <position name="fr3_actuator6" joint="fr3_joint6" kp="2000" kv="200" ctrlrange="0.5445 4.5169" forcerange="-12.0 12.0"/>
    <position name="fr3_actuator7" joint="fr3_joint7" kp="2000" kv="200" ctrlrange="-3.0159 3.0159" forcerange="-12.0 12.0"/>
    <position name="fr3_gripper" joint="fr3_finger_joint1" kp="2000" kv="60" ctrlrange="0 0.04" forcerange="-70.0 70.0"/>
  </actuator>
</mujoco>
