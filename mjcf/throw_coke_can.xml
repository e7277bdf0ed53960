<!-- The throwing scene with the coke_can: load this file in MuJoCo's own tools (python -m mujoco.viewer). -->
<mujoco model="safethrow coke_can">
  <include file="scene.xml"/>
  <include file="objects/coke_can.xml"/>
</mujoco>
