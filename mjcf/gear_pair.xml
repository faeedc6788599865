<!--
  gearmj: 6-DOF spur gear pair of the paper's Eq. 11, at the Table 1 values (SI units).

  DOFs (Eq. 11 order): y1, y2 (bearing slides), theta_1, theta_2 (gears),
  theta_m (motor), theta_b (load disk).  Code finds them by joint name.

  Gravity is off on purpose: the equations of motion (Eqs. 3-8) are written for small
  motion about the static equilibrium, where gravity is balanced by the bearing preload
  and drops out.  Keeping it would only add a constant bearing sag.

  The mesh is the fixed tendon "mesh": its length is the mesh deflection of Eq. 9,
  delta = y1 - y2 + R_b1 theta_1 - R_b2 theta_2, with stiffness k_t and damping c_t.
  k_t is in N/m (ERRATA #4); R_b1, R_b2 use the printed 87 and 147 mm (ERRATA #5).
  The shafts are fixed tendons too (theta_m - theta_1 and theta_2 - theta_b, so the
  tendon "length" is a twist angle and the stiffness is in N m/rad).

  Every other parameter set is made from this file by editing the compiled MjSpec
  (gearmj.model.build_model); there is no second hand-written model.
-->
<mujoco model="gear_pair">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4">
    <!-- no contacts, limits or equality constraints exist: skip those pipeline stages -->
    <flag constraint="disable" contact="disable" equality="disable" limit="disable"
          frictionloss="disable" warmstart="disable" midphase="disable" filterparent="disable"/>
  </option>

  <worldbody>
    <body name="motor" pos="-0.4 0 0">
      <joint name="theta_m" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.6 0.6 0.6"/>
    </body>
    <body name="gear1" pos="0 0 0">
      <joint name="y1" type="slide" axis="0 1 0" stiffness="1e7" damping="4000"/>
      <joint name="theta_1" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="0.9" diaginertia="0.001 0.001 0.001"/>
    </body>
    <body name="gear2" pos="0 0.117 0">
      <joint name="y2" type="slide" axis="0 1 0" stiffness="1e7" damping="4000"/>
      <joint name="theta_2" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="2.6" diaginertia="0.01 0.01 0.01"/>
    </body>
    <body name="load" pos="0.4 0.117 0">
      <joint name="theta_b" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.5 0.5 0.5"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="mesh" stiffness="2.75e8" damping="1000" springlength="0">
      <joint joint="y1" coef="1"/>
      <joint joint="y2" coef="-1"/>
      <joint joint="theta_1" coef="0.087"/>
      <joint joint="theta_2" coef="-0.147"/>
    </fixed>
    <fixed name="input_shaft" stiffness="4e7" damping="300" springlength="0">
      <joint joint="theta_m" coef="1"/>
      <joint joint="theta_1" coef="-1"/>
    </fixed>
    <fixed name="output_shaft" stiffness="4e7" damping="300" springlength="0">
      <joint joint="theta_2" coef="1"/>
      <joint joint="theta_b" coef="-1"/>
    </fixed>
  </tendon>

  <!-- Time-varying part of the mesh stiffness (issue 6).  Affine gain on the mesh tendon:
       force = (gainprm[1] * length) * ctrl = -delta * ctrl, so a control of dk(t) [N/m] adds
       the spring force -dk(t) delta inside MuJoCo's step (all RK4 stages).  With ctrl = 0
       (the linear model) it does nothing; it does not enter K, which comes from
       qfrc_spring. -->
  <actuator>
    <general name="mesh_stiffness_variation" tendon="mesh" gaintype="affine" gainprm="0 -1 0"
             biastype="none" ctrllimited="false"/>
  </actuator>
</mujoco>
