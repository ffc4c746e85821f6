<!-- The room every scene starts from: physics options, lights, floor and a table. -->
<mujoco model="compliant-ds world">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="150" elevation="-20"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="4096" offsamples="4"/>
    <map znear="0.02"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.94 0.97" rgb2="0.62 0.7 0.8"
             width="512" height="512"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.83 0.85" rgb2="0.74 0.75 0.78"
             width="512" height="512" mark="edge" markrgb="0.7 0.7 0.72"/>
    <material name="floor" texture="floor" texrepeat="6 6" reflectance="0.05"/>
    <material name="table_top" rgba="0.55 0.42 0.3 1" specular="0.2"/>
    <material name="table_leg" rgba="0.3 0.3 0.32 1"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.5 -1.5 3.5" dir="-0.4 0.4 -1" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <light name="fill" pos="-2 2 3" dir="0.5 -0.5 -1" diffuse="0.3 0.3 0.32" castshadow="false"/>
    <geom name="floor" type="plane" size="6 6 0.1" material="floor" contype="1" conaffinity="3"/>
  </worldbody>
</mujoco>
