<mujoco model="phantom_premium scene">
  <!-- The Phantom Premium on its base plate, on a floor, lit: for viewing and recordings.
       The simulator loads phantom_premium.xml and adds the trainee's hand to it. -->
  <include file="phantom_premium.xml"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture type="2d" name="floor" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="floor" texture="floor" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" pos="0 0 -0.217" type="plane" material="floor"
      contype="0" conaffinity="0" group="2"/>
    <geom name="base_plate" class="housing" type="box" pos="-0.07 0 -0.205"
      size="0.10 0.10 0.012"/>
  </worldbody>
</mujoco>
