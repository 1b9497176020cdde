<!--
  IRB1400-class arm for the adaptive-ILC experiment (Norrlof 2002, Section V).

  Geometry: ABB IRB 1400 public data (reach 1.44 m, payload 5 kg, robot mass 225 kg):
  axis 2 at 150 mm forward / 475 mm up from the base, lower arm 600 mm, elbow offset 120 mm,
  upper arm 720 mm to the wrist centre, wrist centre to flange 85 mm.
  Masses and inertias: estimates for a 225 kg robot (see docs/robot-experiment.md).

  Convention read by the experiment code (another MJCF robot must follow it):
    joints  axis1, axis2, axis3     the three main link joints (hinges)
    joints  motor1, motor2, motor3  the motor rotors (hinges, armature = rotor inertia,
                                    damping = viscous and frictionloss = Coulomb friction)
    tendons gearbox1..3             fixed tendons  L = motor/N - axis  with stiffness k and
                                    damping c: the elastic gearbox, tau = k L + c dL/dt on
                                    the link and -tau/N on the motor; N = 1/coef(motor)
    site    wcp                     the wrist centre point that follows the path
  The wrist axes 4-6 are welded (no joints); the payload hangs 150 mm beyond the wrist centre.
-->
<mujoco model="irb1400">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.9 0.5 0.1 1"/>
    <joint limited="false"/>
  </default>

  <worldbody>
    <geom name="base" type="cylinder" pos="0 0 0.1" size="0.2 0.1" rgba="0.3 0.3 0.3 1"/>

    <!-- Axis 1: the carousel, turning about the vertical. -->
    <body name="carousel" pos="0 0 0">
      <joint name="axis1" type="hinge" axis="0 0 1" range="-2.967 2.967"/>
      <inertial pos="0.04 0 0.28" mass="55" diaginertia="1.2 1.2 0.9"/>
      <geom type="cylinder" pos="0 0 0.3" size="0.16 0.12"/>

      <!-- Axis 2: the lower arm (600 mm), q2 = 0 vertical, positive tilting forward. -->
      <body name="lower_arm" pos="0.15 0 0.475">
        <joint name="axis2" type="hinge" axis="0 1 0" range="-1.22 1.22"/>
        <inertial pos="0 0 0.3" mass="22" diaginertia="0.75 0.75 0.08"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.6" size="0.07"/>

        <!-- Axis 3: the upper arm, q3 = 0 horizontal, positive tilting down. Motors 4-6 sit
             behind the elbow and act as a counterweight, hence the short COM offset. -->
        <body name="upper_arm" pos="0 0 0.6">
          <joint name="axis3" type="hinge" axis="0 1 0" range="-1.13 1.22"/>
          <inertial pos="0.15 0 0.10" mass="28" diaginertia="0.15 2.0 2.0"/>
          <geom type="capsule" fromto="-0.2 0 0.12 0.72 0 0.12" size="0.06"/>

          <!-- Wrist (axes 4-6 held fixed) with its site at the wrist centre. -->
          <body name="wrist" pos="0.72 0 0.12">
            <inertial pos="0 0 0" mass="6" diaginertia="0.02 0.02 0.02"/>
            <site name="wcp" pos="0 0 0" size="0.02"/>
            <geom type="sphere" size="0.05"/>
            <!-- 5 kg payload: flange at 85 mm, load centre 150 mm beyond the wrist centre. -->
            <body name="payload" pos="0.15 0 0">
              <inertial pos="0 0 0" mass="5" diaginertia="0.02 0.02 0.02"/>
              <geom type="box" size="0.05 0.05 0.05" rgba="0.2 0.4 0.8 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- Motor rotors: AC servo motors, rotor inertia as armature (kg m^2), viscous friction
         (N m s/rad) and Coulomb friction (N m), all motor side. They are mounted on the
         world; their reaction through the (generalised) gearbox tendon is exact, only the
         small gyroscopic coupling with axis 1 is left out. -->
    <body name="rotor1" pos="-0.3 0 0.1">
      <joint name="motor1" type="hinge" axis="0 0 1" armature="5e-4" damping="8e-4" frictionloss="0.10"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
    </body>
    <body name="rotor2" pos="-0.3 0.2 0.1">
      <joint name="motor2" type="hinge" axis="0 0 1" armature="5e-4" damping="8e-4" frictionloss="0.10"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
    </body>
    <body name="rotor3" pos="-0.3 -0.2 0.1">
      <joint name="motor3" type="hinge" axis="0 0 1" armature="2.5e-4" damping="5e-4" frictionloss="0.06"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
    </body>
  </worldbody>

  <!-- Elastic gearboxes, gear ratio 118:1 (coef 1/118 on the motor). Stiffness (N m/rad) and
       damping (N m s/rad) on the arm side. The stiffness is an ASSUMPTION, not verified against
       a source: about half of the 1.7e5-3.7e5 N m/rad (50-110 N m/arcmin) assumed for a cycloid
       reducer of this size, for bearings, shafts and structure. The arm's lowest modes with the
       motors held are then at 9-21 Hz (unverified against measured data of such an arm), the
       motor-torque-to-motor-speed resonances at 24-31 Hz; damping about 5 % of critical on the
       latter. docs/robot-experiment.md shows the verdicts at twice this stiffness. -->
  <tendon>
    <fixed name="gearbox1" stiffness="1.5e5" damping="100" springlength="0">
      <joint joint="motor1" coef="0.00847457627118644"/>
      <joint joint="axis1" coef="-1"/>
    </fixed>
    <fixed name="gearbox2" stiffness="1.5e5" damping="100" springlength="0">
      <joint joint="motor2" coef="0.00847457627118644"/>
      <joint joint="axis2" coef="-1"/>
    </fixed>
    <fixed name="gearbox3" stiffness="6e4" damping="45" springlength="0">
      <joint joint="motor3" coef="0.00847457627118644"/>
      <joint joint="axis3" coef="-1"/>
    </fixed>
  </tendon>
</mujoco>
