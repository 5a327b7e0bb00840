<mujoco model="tendon_finger scene">
  <!--
    The finger of finger.xml and the environment of Section 4: a rigid cylinder (axis along
    finger_base z) on a spring-mounted slide along the contact normal n = [-3, 6, 0]/|.|.
    The fingertip pad touches it through a stiff contact pair (constant impedance 0.9) whose
    small static compliance the simulator subtracts from env_spring's, so that the measured
    contact stiffness is environment.stiffness (10,000 or 80,000 N/m in the paper;
    docs/model.md). The carriage's two slides (env_normal along n, env_axial along z) carry the
    prescribed surface motion (step, constant velocity); the simulator drives them. env_base's
    pose (the placement) and all values marked "config" are rewritten from
    hand_sim_node.sim_config at load.
  -->
  <include file="finger.xml"/>

  <statistic center="0.045 0.055 0" extent="0.14"/>

  <visual>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.25 0.25 0.25" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="120" elevation="-35" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
    <material name="surface" rgba="0.9 0.55 0.2 1" specular="0.3"/>
    <material name="mount" rgba="0.4 0.4 0.45 1"/>
  </asset>

  <default>
    <default class="environment">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
      <joint type="slide" axis="1 0 0" damping="0" limited="false"/>
      <!-- the surface collides with the finger links (contype 2) -->
      <default class="surface">
        <geom type="cylinder" size="0.02 0.1" conaffinity="2" group="1" friction="0.28"
          material="surface"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0.05 0.05 0.5" dir="0 0 -1" directional="true" diffuse="0.45 0.45 0.45"/>
    <!-- visual floor below everything (no collision) -->
    <geom name="floor" type="plane" size="0.3 0.3 0.01" pos="0 0 -0.12" material="groundplane"
      contype="0" conaffinity="0"/>
    <!-- top view of the flexion plane (x right, y up) and a perspective view of the contact -->
    <camera name="overview" pos="0.045 0.055 0.32" xyaxes="1 0 0 0 1 0" fovy="40"/>
    <camera name="contact" mode="targetbody" target="distal" pos="-0.03 0.21 0.13" fovy="45"/>

    <!-- placement (config environment.placement): origin on the cylinder axis, x along n -->
    <body name="env_base" pos="0.06815712 0.04407197 0" quat="0.52573111 0 0 0.85065081"
      childclass="environment">
      <!-- prescribed motion of the surface mount; huge armature: the contact forces cannot
           move it within a control period, and the simulator pins it each period -->
      <body name="env_carriage" gravcomp="1">
        <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
        <joint name="env_normal" axis="1 0 0" armature="10000"/>
        <joint name="env_axial" axis="0 0 1" armature="10000"/>
        <geom name="mount" type="box" size="0.004 0.012 0.004" pos="-0.026 0 0" material="mount"
          group="1"/>
        <!-- the spring-mounted cylinder: env_spring stiffness/damping (config) -->
        <body name="env_cylinder" gravcomp="1">
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          <joint name="env_spring" stiffness="10000" damping="5" springref="0"/>
          <geom name="env_surface" class="surface"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the fingertip contact: elliptic Coulomb friction mu (config environment.friction),
         stiff (constant impedance 0.9, timeconst rewritten to 2 timesteps at load); its small
         static compliance (1 - d) A tc^2 is subtracted from the spring's (docs/model.md) -->
    <pair name="fingertip_contact" geom1="fingertip_pad" geom2="env_surface" condim="3"
      friction="0.28 0.28 0.005 0.0001 0.0001" solref="0.0005 1"
      solimp="0.9 0.9 0.001 0.5 2"/>
  </contact>
</mujoco>
