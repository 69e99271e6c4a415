<launch>
  <!-- The job's planning and segmentation over ROS vs in process (docs/planner.md): prmce_planner with the shipped
       planner.yaml at roadmap_nodes, leaf_segmenter with the shipped perception.yaml, and the bench node, which
       writes JSON to $(arg output). -->
  <arg name="output" default="/tmp/bench_job_services.json"/>
  <arg name="roadmap_nodes" default="1500"/>
  <arg name="queries" default="300"/>
  <arg name="segmentations" default="10"/>
  <node name="prmce_planner" pkg="leaf_probe" type="prmce_planner" required="true">
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="build_missing_roadmap" value="true"/>
    <rosparam param="cloud_topics">[]</rosparam>
  </node>
  <node name="leaf_segmenter" pkg="leaf_probe" type="leaf_segmenter" required="true"/>
  <node name="bench" pkg="leaf_probe" type="bench_job_services" required="true" output="screen">
    <param name="output" value="$(arg output)"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="queries" value="$(arg queries)"/>
    <param name="segmentations" value="$(arg segmentations)"/>
  </node>
</launch>
