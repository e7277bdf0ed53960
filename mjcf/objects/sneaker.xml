<!-- Sneaker (one shoe, men's EU 42): 290 x 100 x 110 mm, 0.30 kg; heel and sole heavier than the toe.
     Object frame: x along the gripper's x (across the palm), y across the fingers, z along the tool axis.
     Inertia follows from the geoms' shapes and masses (uniform density per geom). The body starts where
     the home keyframe's gripper holds it, so the grasp weld is satisfied at qpos0. -->
<mujoco>
  <worldbody>
    <body name="object" pos="-0.725582 0.456770 1.646964" quat="-0.049179 0.178023 -0.008909 -0.982756">
      <freejoint name="object_free"/>
      <geom name="object_sole" type="box" size="0.145 0.05 0.015" pos="0 0 -0.04" mass="0.12" rgba="0.9 0.9 0.9 1"/>
      <geom name="object_heel" type="box" size="0.075 0.045 0.04" pos="-0.07 0 0.015" mass="0.12" rgba="0.2 0.3 0.7 1"/>
      <geom name="object_toe" type="box" size="0.06 0.045 0.025" pos="0.08 0 0" mass="0.06" rgba="0.2 0.3 0.7 1"/>
    </body>
  </worldbody>
  <equality>
    <!-- The grasp: held at the gripper's grasp site; switched off (eq_active = 0) at release. -->
    <weld name="grasp" body1="left_gripper" body2="object" relpose="0 0 0.2 1 0 0 0" solref="0.004 1"/>
  </equality>
</mujoco>
