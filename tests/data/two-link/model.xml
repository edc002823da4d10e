<!-- Test device: planar 2-link arm in the x-y plane, gravity along -y (in the plane), so that the
     closed forms of M(q), c(q, qd), g(q), J(q) and Jdot*qdot of a textbook 2R arm apply:
     l1 = 0.3, lc1 = 0.15, m1 = 2.0, I1 = 0.02; l2 = 0.25, lc2 = 0.1, m2 = 1.5, I2 = 0.01. -->
<mujoco model="two-link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 -9.81 0"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-3 3"/>
      <inertial pos="0.15 0 0" mass="2.0" diaginertia="0.02 0.02 0.02"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 0 1" range="-3 3"/>
        <inertial pos="0.1 0 0" mass="1.5" diaginertia="0.01 0.01 0.01"/>
        <site name="ee" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1"/>
    <motor joint="j2"/>
  </actuator>
</mujoco>
