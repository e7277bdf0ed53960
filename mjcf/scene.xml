<!--
  The throwing scene: the dual-UR5e robot plus floor, light, table, basket and eight obstacle slots.
  Basket and obstacles are mocap bodies, placed per episode through mjData.mocap_pos (no recompiles).
  Unused obstacle slots are parked under the floor, where mocap bodies touch nothing.
  Load a scene with a throwable object from mjcf/throw_<object>.xml.
-->
<mujoco model="safethrow scene">
  <include file="dual_ur5e.xml"/>

  <statistic center="0.9 0.2 0.6" extent="2.2"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="200" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <default>
    <default class="basket">
      <geom type="box" rgba="0.6 0.45 0.25 1" group="2"/>
    </default>
    <default class="obstacle">
      <geom type="box" size="0.2 0.2 0.35" rgba="0.85 0.3 0.6 1" group="2"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.8 0 3.0" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
    <!-- The table stands in front of the static right arm, out of the throwing arm's underarm swing. -->
    <body name="table" pos="0.55 -0.75 0">
      <geom name="table_top" type="box" size="0.2 0.25 0.3" pos="0 0 0.3" rgba="0.5 0.35 0.2 1" group="2"/>
    </body>

    <!-- Basket: inner 0.45 x 0.45 x 0.25 m, 20 mm walls and bottom (thick enough that a fast object
         cannot tunnel through in one step); the body origin is the centre of its floor footprint. -->
    <body name="basket" mocap="true" pos="1.5 0.3 0">
      <geom name="basket_bottom" class="basket" size="0.245 0.245 0.01" pos="0 0 0.01"/>
      <geom name="basket_wall_px" class="basket" size="0.01 0.245 0.125" pos="0.235 0 0.145"/>
      <geom name="basket_wall_nx" class="basket" size="0.01 0.245 0.125" pos="-0.235 0 0.145"/>
      <geom name="basket_wall_py" class="basket" size="0.225 0.01 0.125" pos="0 0.235 0.145"/>
      <geom name="basket_wall_ny" class="basket" size="0.225 0.01 0.125" pos="0 -0.235 0.145"/>
    </body>

    <!-- Obstacle slots: one box each, centred on the body origin. -->
    <body name="obstacle_0" mocap="true" pos="20 0 -5"><geom name="obstacle_0" class="obstacle"/></body>
    <body name="obstacle_1" mocap="true" pos="20 1 -5"><geom name="obstacle_1" class="obstacle"/></body>
    <body name="obstacle_2" mocap="true" pos="20 2 -5"><geom name="obstacle_2" class="obstacle"/></body>
    <body name="obstacle_3" mocap="true" pos="20 3 -5"><geom name="obstacle_3" class="obstacle"/></body>
    <body name="obstacle_4" mocap="true" pos="20 4 -5"><geom name="obstacle_4" class="obstacle"/></body>
    <body name="obstacle_5" mocap="true" pos="20 5 -5"><geom name="obstacle_5" class="obstacle"/></body>
    <body name="obstacle_6" mocap="true" pos="20 6 -5"><geom name="obstacle_6" class="obstacle"/></body>
    <body name="obstacle_7" mocap="true" pos="20 7 -5"><geom name="obstacle_7" class="obstacle"/></body>
  </worldbody>

  <keyframe>
    <!-- The demonstration's start pose (configs/demos/throw_demo.csv) with the gripper half closed;
         ctrl = the same setpoints and zero velocity setpoints, so it rests when stepped. -->
    <key name="home" qpos="-0.1 -2.0 -1.5 -1.5707963 -1.5707963 -1.5707963 0.045 0.045"
         ctrl="-0.1 -2.0 -1.5 -1.5707963 -1.5707963 -1.5707963 0 0 0 0 0 0 0.045 0.045"/>
  </keyframe>
</mujoco>
