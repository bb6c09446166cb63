<!-- The comfort monitor with the interaction model publishing segment predictions:
     ros2 launch trc_monitor comfort_monitor_sim.launch.xml
     trc_launch (trc_monitor/ros/launch.py) reads this file too, where ROS launch is absent. -->
<launch>
  <arg name="params_file" default="$(find-pkg-share trc_monitor)/config/comfort_monitor.yaml"
       description="ROS 2 parameter file of comfort_monitor"/>
  <node pkg="trc_monitor" exec="interaction_sim" name="interaction_sim" output="screen"/>
  <node pkg="trc_monitor" exec="comfort_monitor" name="comfort_monitor" output="screen">
    <param from="$(var params_file)"/>
  </node>
</launch>
