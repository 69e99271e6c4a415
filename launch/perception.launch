<!-- Perception nodes of leaf_probe (docs/perception.md): profilometer sweep assembly and leaf segmentation. -->
<launch>
  <arg name="config_file" default="$(find leaf_probe)/config/perception.yaml" doc="the perception configuration (sweep assembly, segmentation)"/>
  <node name="sweep_assembler" pkg="leaf_probe" type="sweep_assembler" output="screen">
    <param name="config_file" value="$(arg config_file)"/>
  </node>
  <node name="leaf_segmenter" pkg="leaf_probe" type="leaf_segmenter" output="screen">
    <param name="config_file" value="$(arg config_file)"/>
  </node>
</launch>
