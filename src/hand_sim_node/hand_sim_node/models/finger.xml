<mujoco model="tendon_finger">
  <!--
    Three-DOF, four-joint tendon-driven finger (Robonaut-2 size) after "The Control of
    Tendon-Driven Dexterous Hands with Joint Simulation", Sections 2 and 3.3.

    Kinematics (Eq. 12, Table 1): the body frames are the D-H frames O1..O4 of Fig. 7; every
    link extends along its local +y; theta1 rotates about x, theta2..theta4 about z; the
    fingertip site sits L4 = 20 mm beyond joint 4 (L4 is not printed in the paper). Flexion is
    negative theta. Lengths in metres, angles in radians, masses in kg.

    Tendons (Eq. 3): one fixed tendon per tendon t1..t4 over joints 1-3 with coefficients
    -R[:, j], so its length is the joint-side path length -R^T theta and the generalized force
    of a tension f >= 0 is exactly R f. Each tendon is driven by a `general` actuator whose
    force is -(k (f_pre/k + s + length) + c d(length)/dt), clamped to [-max_tension, 0]: a
    tendon only pulls. ctrl is the spool (lead-screw carriage) position s in m.
    The stiffness, damping, pretension and limits below are the defaults of
    hand_sim_node.sim_config; the simulator rewrites them from its configuration at load.

    Coupling (Eq. 17): theta4 follows theta3 through a joint equality whose quartic is the
    minimax fit of Eq. 17 (branch -1: the distal joint flexes with the middle one) over
    theta3 in [-1.6, 0] rad; fit error 3.0e-4 rad. See docs/model.md.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.00025" integrator="implicitfast" cone="elliptic" impratio="10"
    tolerance="1e-12" gravity="0 0 -9.81">
    <flag autoreset="disable"/>
  </option>

  <default>
    <default class="finger">
      <joint type="hinge" damping="0" armature="0" solreflimit="0.002 1"
        solimplimit="0.95 0.99 0.001"/>
      <site group="4" size="0.002" rgba="1 0.2 0.2 1"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" material="link"/>
        <default class="pulley">
          <geom type="cylinder" material="pulley"/>
        </default>
      </default>
      <default class="collision">
        <!-- links touch the environment (conaffinity 2) but not each other -->
        <geom type="capsule" contype="2" conaffinity="0" group="3" density="0" friction="0.28"
          material="collision"/>
        <default class="fingertip_pad">
          <!-- the pad touches the surface only through the explicit contact pair of scene.xml -->
          <geom type="sphere" size="0.009" contype="0" conaffinity="0" material="pad"/>
        </default>
      </default>
      <default class="tendon_drive">
        <!-- force = -k*ctrl - f_pre - k*length - c*velocity, clamped to [-max_tension, 0] -->
        <general dyntype="none" gaintype="fixed" biastype="affine" gainprm="-100000"
          biasprm="-60 -100000 -30" forcelimited="true" forcerange="-250 0" ctrllimited="true"
          ctrlrange="-0.025 0.025"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.62 0.66 0.72 1" specular="0.4" shininess="0.4"/>
    <material name="palm" rgba="0.32 0.34 0.38 1"/>
    <material name="pulley" rgba="0.85 0.62 0.25 1"/>
    <material name="pad" rgba="0.15 0.15 0.17 1"/>
    <material name="collision" rgba="0.2 0.6 0.9 0.3"/>
  </asset>

  <worldbody>
    <!-- finger_base = O0 of Fig. 7 = the frame of every Cartesian quantity -->
    <body name="finger_base" childclass="finger">
      <site name="finger_base"/>
      <geom name="palm" class="visual" type="box" size="0.012 0.008 0.012" pos="0 0.008 0"
        material="palm"/>
      <geom class="visual" type="cylinder" size="0.004 0.003" pos="0 0.0185 0" zaxis="0 1 0"
        material="palm"/>
      <!-- O1: L0 = 21 mm along y, theta1 about x (abduction) -->
      <body name="knuckle" pos="0 0.021 0">
        <inertial pos="0 0.0045 0" mass="0.010" diaginertia="2.7e-7 4.05e-7 2.7e-7"/>
        <joint name="j1_abduction" axis="1 0 0" range="-0.35 0.35"/>
        <geom class="pulley" size="0.0055 0.004" zaxis="1 0 0"/>
        <geom class="visual" fromto="0 0 0 0 0.009 0" size="0.0075"/>
        <!-- O2: L1 = 9 mm, theta2 about z (MCP flexion) -->
        <body name="proximal" pos="0 0.009 0">
          <inertial pos="0 0.0225 0" mass="0.020" diaginertia="3.695e-6 6.4e-7 3.695e-6"/>
          <joint name="j2_mcp" axis="0 0 1" range="-1.6 0.3"/>
          <geom class="pulley" size="0.0052 0.0085"/>
          <geom class="visual" fromto="0 0 0 0 0.045 0" size="0.008"/>
          <geom name="proximal_collision" class="collision" fromto="0 0.008 0 0 0.040 0"
            size="0.008"/>
          <!-- O3: L2 = 45 mm, theta3 about z (PIP flexion) -->
          <body name="middle" pos="0 0.045 0">
            <inertial pos="0 0.015 0" mass="0.012" diaginertia="1.092e-6 3.84e-7 1.092e-6"/>
            <joint name="j3_pip" axis="0 0 1" range="-1.6 0"/>
            <geom class="pulley" size="0.005 0.0085"/>
            <geom class="visual" fromto="0 0 0 0 0.030 0" size="0.008"/>
            <geom name="middle_collision" class="collision" fromto="0 0.006 0 0 0.025 0"
              size="0.008"/>
            <!-- O4: L3 = 30 mm, theta4 about z (DIP, coupled to theta3 by Eq. 17) -->
            <body name="distal" pos="0 0.030 0">
              <inertial pos="0 0.0145 0" mass="0.008" diaginertia="6.887e-7 2.56e-7 6.887e-7"/>
              <joint name="j4_dip" axis="0 0 1" range="-1.0 0.1"/>
              <geom class="visual" fromto="0 0 0 0 0.020 0" size="0.0075"/>
              <geom name="distal_collision" class="collision" fromto="0 0.004 0 0 0.010 0"
                size="0.0075"/>
              <!-- A5: the fingertip, L4 = 20 mm beyond joint 4 (assumed, docs/model.md) -->
              <geom class="visual" type="sphere" size="0.009" pos="0 0.020 0" material="pad"/>
              <geom name="fingertip_pad" class="fingertip_pad" pos="0 0.020 0"/>
              <site name="fingertip" pos="0 0.020 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- coefficients -R[:, j] of Eq. 3: r1 = 5.5, r2 = 5.2, r3 = 5.0 mm -->
    <fixed name="t1">
      <joint joint="j1_abduction" coef="-0.0055"/>
      <joint joint="j2_mcp" coef="-0.0052"/>
    </fixed>
    <fixed name="t2">
      <joint joint="j1_abduction" coef="-0.0055"/>
      <joint joint="j2_mcp" coef="0.0052"/>
    </fixed>
    <fixed name="t3">
      <joint joint="j1_abduction" coef="0.0055"/>
      <joint joint="j2_mcp" coef="-0.0052"/>
      <joint joint="j3_pip" coef="-0.005"/>
    </fixed>
    <fixed name="t4">
      <joint joint="j1_abduction" coef="0.0055"/>
      <joint joint="j2_mcp" coef="0.0052"/>
      <joint joint="j3_pip" coef="0.005"/>
    </fixed>
  </tendon>

  <equality>
    <!-- theta4 = poly(theta3), Eq. 17 branch -1; solref is rewritten to 2 timesteps at load -->
    <joint name="dip_coupling" joint1="j4_dip" joint2="j3_pip"
      polycoef="-0.00591931311631 0.143276987138 -0.4362991257 -0.156388526409 -0.0207393566381"
      solref="0.0005 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>

  <actuator>
    <general name="spool_t1" class="tendon_drive" tendon="t1"/>
    <general name="spool_t2" class="tendon_drive" tendon="t2"/>
    <general name="spool_t3" class="tendon_drive" tendon="t3"/>
    <general name="spool_t4" class="tendon_drive" tendon="t4"/>
  </actuator>

  <keyframe>
    <!-- straight finger, theta4 = poly(0); spools at 0: every tendon at its pretension -->
    <key name="home" qpos="0 0 0 -0.00591931311631" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
