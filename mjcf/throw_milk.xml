<!-- The throwing scene with the milk: load this file in MuJoCo's own tools (python -m mujoco.viewer). -->
<mujoco model="safethrow milk">
  <include file="scene.xml"/>
  <include file="objects/milk.xml"/>
</mujoco>
