<!-- Coke can (355 ml, as Gazebo's coke_can model): diameter 67 mm, height 124 mm, 0.390 kg, full (uniform).
     Object frame: x along the gripper's x (across the palm), y across the fingers, z along the tool axis.
     Inertia follows from the geoms' shapes and masses (uniform density per geom). The body starts where
     the home keyframe's gripper holds it, so the grasp weld is satisfied at qpos0. -->
<mujoco>
  <worldbody>
    <body name="object" pos="-0.725582 0.456770 1.646964" quat="-0.049179 0.178023 -0.008909 -0.982756">
      <freejoint name="object_free"/>
      <geom name="object_can" type="cylinder" size="0.0335 0.062" euler="0 1.5707963 0" mass="0.39" rgba="0.8 0.1 0.1 1"/>
    </body>
  </worldbody>
  <equality>
    <!-- The grasp: held at the gripper's grasp site; switched off (eq_active = 0) at release. -->
    <weld name="grasp" body1="left_gripper" body2="object" relpose="0 0 0.2 1 0 0 0" solref="0.004 1"/>
  </equality>
</mujoco>
