<!--
  KUKA LBR iiwa 14 R820 with a convex ultrasound probe, a patient table and a
  breathing abdomen skin. Written in this project from the published kinematics
  (DH: d = 0.36, 0, 0.42, 0, 0.40, 0, 0.126 m; alpha = -90, 90, 90, -90, -90, 90, 0 deg;
  a = 0), not copied from any vendor or ROS description.

  Body k (link1 .. link7) sits at DH frame k-1 and rotates about its local z, so the
  MJCF forward kinematics is the DH product by construction (tested in
  tests/sim/test_robot.py). Units: m, kg, s; joint ranges in degrees.

  World frame W = robot base, z up. The patient lies supine on the table in front of
  the robot (+x), head toward +y; sim/robot.py owns that placement (W_T_PATIENT).
  Only one contact is live: the explicit probe-face / skin pair (frictionless,
  condim 1, as gel makes it). Link, table and abdomen-volume geoms exist for
  collision studies but have contype = conaffinity = 0 by default; robot.load_model
  (collisions="all") switches them on.
-->
<mujoco model="iiwa14_us">
  <compiler angle="degree" autolimits="true"/>
  <!-- 2 ms step: 50 substeps per 10 Hz ultrasound frame; Euler integrates joint
       damping implicitly, which keeps the arm stable at this step. One Newton iteration
       (4 line-search steps) solves the single probe/skin contact: full sweeps are bit-identical
       to 4 iterations / 8 steps on the CPU, and on an H100 each substep is 40 % cheaper (every
       solver loop is a device while loop; docs/bench-history.md, 2026-12-15, eec15fb). -->
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81" cone="pyramidal"
          solver="Newton" iterations="1" ls_iterations="4">
    <flag energy="disable"/>
  </option>

  <default>
    <default class="iiwa">
      <!-- damping N m s/rad and armature kg m^2 (reflected rotor inertia of the
           harmonic drives, order 0.1) keep the explicit part of Euler stable. -->
      <joint type="hinge" axis="0 0 1" limited="true" damping="2.0" armature="0.1"/>
      <geom type="capsule" contype="0" conaffinity="0" group="3" rgba="0.95 0.55 0.1 1"/>
      <!-- torque actuators; ctrlrange = rated max joint torque of the iiwa 14, N m -->
      <motor ctrllimited="true"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.5 0 2.0" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05" pos="0 0 -0.75" class="visual"
          rgba="0.8 0.8 0.8 1"/>
    <!-- robot pedestal (visual), base at the world origin -->
    <geom name="pedestal" type="cylinder" size="0.12 0.375" pos="0 0 -0.375" class="visual"
          rgba="0.3 0.3 0.3 1"/>
    <!-- patient table: top at z = -0.08 m, 0.6 m wide (x), 2 m long (y), centred 0.6 m
         in front of the robot -->
    <geom name="table" type="box" size="0.30 1.0 0.02" pos="0.60 0 -0.10"
          contype="0" conaffinity="0" group="3" rgba="0.6 0.6 0.7 1"/>
    <!-- abdomen volume (torso approximated by a capsule along y, radius 0.14 m, its
         top near z = 0.20 m where the breathing skin body sits at rest) -->
    <geom name="abdomen" type="capsule" size="0.14 0.25" pos="0.60 0 0.06" euler="90 0 0"
          contype="0" conaffinity="0" group="3" rgba="0.9 0.75 0.65 0.4"/>

    <!-- Breathing skin: a mocap body whose plane is, at every physics step, the tangent
         plane of the volunteer's skin under the probe, lifted by the breathing offset
         (sim/rollout.py sets mocap_pos / mocap_quat). z of the plane = outward normal. -->
    <body name="skin" mocap="true" pos="0.60 0 0.20">
      <geom name="skin" type="plane" size="0.3 0.3 0.01" rgba="0.9 0.7 0.6 0.3"
            contype="0" conaffinity="0" group="2"/>
    </body>

    <body name="link0">
      <geom name="link0" type="cylinder" size="0.11 0.08" pos="0 0 0.08"
            contype="0" conaffinity="0" group="3" rgba="0.3 0.3 0.3 1"/>
      <!-- link1: DH frame 0, joint A1 -->
      <body name="link1" childclass="iiwa">
        <inertial pos="0 -0.03 0.12" mass="4.0" diaginertia="0.10 0.09 0.02"/>
        <joint name="joint1" range="-170 170"/>
        <geom name="link1" size="0.075" fromto="0 0 0.10 0 0 0.36"/>
        <!-- link2: DH frame 1 (d1 = 0.36 m, alpha1 = -90 deg) -->
        <body name="link2" pos="0 0 0.36" euler="-90 0 0">
          <inertial pos="0 -0.04 0.04" mass="4.0" diaginertia="0.05 0.018 0.044"/>
          <joint name="joint2" range="-120 120"/>
          <geom name="link2" size="0.075" fromto="0 0 -0.06 0 0 0.06"/>
          <!-- link3: DH frame 2 (d2 = 0, alpha2 = +90 deg) -->
          <body name="link3" euler="90 0 0">
            <inertial pos="0 0.03 0.21" mass="3.0" diaginertia="0.08 0.075 0.01"/>
            <joint name="joint3" range="-170 170"/>
            <geom name="link3" size="0.07" fromto="0 0 0.10 0 0 0.42"/>
            <!-- link4: DH frame 3 (d3 = 0.42 m, alpha3 = +90 deg) -->
            <body name="link4" pos="0 0 0.42" euler="90 0 0">
              <inertial pos="0 0.067 0.034" mass="2.7" diaginertia="0.03 0.01 0.029"/>
              <joint name="joint4" range="-120 120"/>
              <geom name="link4" size="0.07" fromto="0 0 -0.06 0 0 0.06"/>
              <!-- link5: DH frame 4 (d4 = 0, alpha4 = -90 deg) -->
              <body name="link5" euler="-90 0 0">
                <inertial pos="0 0.021 0.20" mass="1.7" diaginertia="0.02 0.018 0.005"/>
                <joint name="joint5" range="-170 170"/>
                <geom name="link5" size="0.06" fromto="0 0 0.10 0 0 0.40"/>
                <!-- link6: DH frame 5 (d5 = 0.40 m, alpha5 = -90 deg) -->
                <body name="link6" pos="0 0 0.40" euler="-90 0 0">
                  <inertial pos="0 0.0006 0.0004" mass="1.8" diaginertia="0.005 0.0036 0.0047"/>
                  <joint name="joint6" range="-120 120"/>
                  <geom name="link6" size="0.06" fromto="0 0 -0.05 0 0 0.05"/>
                  <!-- link7: DH frame 6 (d6 = 0, alpha6 = +90 deg) -->
                  <body name="link7" euler="90 0 0">
                    <inertial pos="0 0 0.10" mass="0.3" diaginertia="0.001 0.001 0.001"/>
                    <joint name="joint7" range="-175 175"/>
                    <geom name="link7" size="0.045" fromto="0 0 0.06 0 0 0.12"/>
                    <!-- flange E: DH frame 7 (d7 = 0.126 m) -->
                    <site name="flange" pos="0 0 0.126" size="0.01"/>
                    <!-- probe + holder, mounted on the flange turned 180 deg about the
                         flange axis (so E_T_P = Tz(0.16 m) Rz(180 deg)); its frame is P's
                         orientation with the origin at the flange -->
                    <body name="probe" pos="0 0 0.126" euler="0 0 180">
                      <!-- holder + convex probe, 0.45 kg, COM 6 cm out from the flange -->
                      <inertial pos="0 0 0.06" mass="0.45" diaginertia="0.0012 0.0012 0.0004"/>
                      <geom name="holder" type="cylinder" size="0.035 0.02" pos="0 0 0.02"
                            class="visual" rgba="0.2 0.2 0.2 1"/>
                      <geom name="probe_body" type="box" size="0.03 0.012 0.045" pos="0 0 0.085"
                            class="visual" rgba="0.85 0.85 0.9 1"/>
                      <!-- transducer face: a capsule whose axis is the elevation (P y) and
                           whose radius is the convex array radius (40 mm); its lowest point
                           is the probe tip P at 0.16 m from the flange -->
                      <geom name="probe_face" type="capsule" size="0.04 0.008" pos="0 0 0.12"
                            euler="90 0 0" contype="0" conaffinity="0" group="2"
                            rgba="0.3 0.5 0.9 1"/>
                      <!-- probe tip P: centre of the transducer face; z into the body,
                           x = image columns (lateral), y = elevation -->
                      <site name="probe_tip" pos="0 0 0.16" size="0.005"/>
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
    <!-- the one live contact: probe face on the skin. condim 1 = frictionless (gel).
         Soft on purpose: the skin plane is a mocap body, so MuJoCo sees it as static and
         its contact damping cannot act on the relative velocity of breathing; a 30 ms time
         constant with impedance 0.5 .. 0.9 over 10 mm keeps the probe on the moving skin
         without chatter (~0.6 mm indentation at 5 N, tuned in C MuJoCo). -->
    <pair name="probe_skin" geom1="skin" geom2="probe_face" condim="1"
          solref="0.03 1" solimp="0.5 0.9 0.01"/>
  </contact>

  <actuator>
    <motor name="tau1" joint="joint1" class="iiwa" ctrlrange="-320 320"/>
    <motor name="tau2" joint="joint2" class="iiwa" ctrlrange="-320 320"/>
    <motor name="tau3" joint="joint3" class="iiwa" ctrlrange="-176 176"/>
    <motor name="tau4" joint="joint4" class="iiwa" ctrlrange="-176 176"/>
    <motor name="tau5" joint="joint5" class="iiwa" ctrlrange="-110 110"/>
    <motor name="tau6" joint="joint6" class="iiwa" ctrlrange="-40 40"/>
    <motor name="tau7" joint="joint7" class="iiwa" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
