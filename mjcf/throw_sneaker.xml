<!-- The throwing scene with the sneaker: load this file in MuJoCo's own tools (python -m mujoco.viewer). -->
<mujoco model="safethrow sneaker">
  <include file="scene.xml"/>
  <include file="objects/sneaker.xml"/>
</mujoco>
