<!-- Four deploy nodes driving the simulated P3DX fleet (p3dx_fleet stands in for four RosAria
     drivers; its odometry frames coincide with the world frame, so every odom_origin is zero).
       roslaunch deploy_sim.launch checkpoint:=/path/actor.bin
     Needs ROS_PACKAGE_PATH to include the build's ros_package directory (see docs/deploy.md). -->
<launch>
  <arg name="checkpoint"/>
  <arg name="initial_poses" default="[2.8, 0.4, 2.5,  -0.6, 2.9, -1.2,  0.3, -2.8, 0.9,  -2.9, -0.5, -2.2]"/>
  <arg name="rate" default="10"/>
  <!-- The gate's limits. Empty: the checkpoint's, when its actor was trained behind the gate
       (env key gate = true), else 0.7 m/s, 1.0 rad/s, 1.0 m/s^2, 2.0 rad/s^2. A value that
       differs from the trained one is logged once at start. -->
  <arg name="v_max" default=""/>
  <arg name="omega_max" default=""/>
  <arg name="accel_max" default=""/>
  <arg name="alpha_max" default=""/>
  <arg name="noise_xy" default="0.0"/>
  <arg name="noise_theta" default="0.0"/>
  <arg name="latency" default="0.0"/>
  <!-- seed of the fleet's counter-based pose noise -->
  <arg name="noise_seed" default="1"/>
  <arg name="drop_robot" default="0"/>
  <arg name="drop_after" default="1000000"/>
  <arg name="output" default="log"/>
  <arg name="controller" default="learned"/>
  <arg name="analytic_gain" default="2.0"/>
  <!-- rviz:=true: rviz and formation_viz; viz:=true: formation_viz alone (deploy_robots.launch) -->
  <arg name="rviz" default="false"/>
  <arg name="viz" default="$(arg rviz)"/>
  <arg name="viz_frame" default="world"/>
  <arg name="trail_length" default="300"/>

  <node pkg="formation_deploy" type="p3dx_fleet_node" name="p3dx_fleet" output="$(arg output)" required="true">
    <rosparam param="initial_poses" subst_value="true">$(arg initial_poses)</rosparam>
    <param name="noise_xy" value="$(arg noise_xy)"/>
    <param name="noise_theta" value="$(arg noise_theta)"/>
    <param name="latency" value="$(arg latency)"/>
    <param name="seed" value="$(arg noise_seed)"/>
    <param name="drop_robot" value="$(arg drop_robot)"/>
    <param name="drop_after" value="$(arg drop_after)"/>
  </node>
  <include file="$(dirname)/deploy_robots.launch">
    <arg name="checkpoint" value="$(arg checkpoint)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="v_max" value="$(arg v_max)"/>
    <arg name="omega_max" value="$(arg omega_max)"/>
    <arg name="accel_max" value="$(arg accel_max)"/>
    <arg name="alpha_max" value="$(arg alpha_max)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="analytic_gain" value="$(arg analytic_gain)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="viz" value="$(arg viz)"/>
    <arg name="viz_frame" value="$(arg viz_frame)"/>
    <arg name="trail_length" value="$(arg trail_length)"/>
  </include>
</launch>
