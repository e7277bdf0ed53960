<!-- The throwing scene with the banana: load this file in MuJoCo's own tools (python -m mujoco.viewer). -->
<mujoco model="safethrow banana">
  <include file="scene.xml"/>
  <include file="objects/banana.xml"/>
</mujoco>
