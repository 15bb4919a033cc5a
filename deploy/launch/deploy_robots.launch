<!-- Four deploy nodes for four real Pioneer 3DX robots, one per robot namespace robot1..robot4.
     Run RosAria on each robot in its namespace (e.g. on robot K:
       ROS_NAMESPACE=robotK rosrun rosaria RosAria _port:=/dev/ttyUSB0 _odom_frame:=robotK/odom
                                                   _base_link_frame:=robotK/base_link)
     and give each robot's odom_origin: where its odometry frame lies in the shared world frame
     (its start pose). Usually each node runs on its robot's own computer: start this file with
     only that robot's group (robot:=K), or all four from one machine for a lab test. -->
<launch>
  <arg name="checkpoint"/>
  <arg name="rate" default="10"/>
  <!-- The gate's limits. Empty: the checkpoint's, when its actor was trained behind the gate
       (env key gate = true), else 0.7 m/s, 1.0 rad/s, 1.0 m/s^2, 2.0 rad/s^2. A value that
       differs from the trained one is logged once at start. -->
  <arg name="v_max" default=""/>
  <arg name="omega_max" default=""/>
  <arg name="accel_max" default=""/>
  <arg name="alpha_max" default=""/>
  <arg name="pose_timeout" default="0.5"/>
  <arg name="peer_timeout" default="0.5"/>
  <arg name="origin1" default="[0.0, 0.0, 0.0]"/>
  <arg name="origin2" default="[0.0, 0.0, 0.0]"/>
  <arg name="origin3" default="[0.0, 0.0, 0.0]"/>
  <arg name="origin4" default="[0.0, 0.0, 0.0]"/>
  <arg name="output" default="log"/>
  <!-- learned (the checkpoint's actors) or analytic (demo: proportional hand-point law, no
       avoidance; the checkpoint still gives the formation's parameters) -->
  <arg name="controller" default="learned"/>
  <arg name="analytic_gain" default="2.0"/>
  <!-- rviz:=true starts rviz with formation.rviz and the formation_viz node it shows (rviz is
       not installed by tools/setup.sh: apt-get install rviz); viz:=true starts formation_viz
       alone (visualization_msgs/MarkerArray on /formation/markers, e.g. for a remote rviz).
       viz_frame is the markers' frame and rviz's fixed frame. -->
  <arg name="rviz" default="false"/>
  <arg name="viz" default="$(arg rviz)"/>
  <arg name="viz_frame" default="world"/>
  <arg name="trail_length" default="300"/>

  <group ns="robot1">
    <node pkg="formation_deploy" type="deploy_node" name="deploy" output="$(arg output)" required="true">
      <param name="checkpoint" value="$(arg checkpoint)"/>
      <param name="robot" value="1"/> <param name="robots" value="4"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="v_max" value="$(arg v_max)"/> <param name="omega_max" value="$(arg omega_max)"/>
      <param name="accel_max" value="$(arg accel_max)"/> <param name="alpha_max" value="$(arg alpha_max)"/>
      <param name="pose_timeout" value="$(arg pose_timeout)"/> <param name="peer_timeout" value="$(arg peer_timeout)"/>
      <param name="controller" value="$(arg controller)"/> <param name="analytic_gain" value="$(arg analytic_gain)"/>
      <param name="odom_frame" value="robot1/odom"/>
      <rosparam param="odom_origin" subst_value="true">$(arg origin1)</rosparam>
    </node>
  </group>
  <group ns="robot2">
    <node pkg="formation_deploy" type="deploy_node" name="deploy" output="$(arg output)" required="true">
      <param name="checkpoint" value="$(arg checkpoint)"/>
      <param name="robot" value="2"/> <param name="robots" value="4"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="v_max" value="$(arg v_max)"/> <param name="omega_max" value="$(arg omega_max)"/>
      <param name="accel_max" value="$(arg accel_max)"/> <param name="alpha_max" value="$(arg alpha_max)"/>
      <param name="pose_timeout" value="$(arg pose_timeout)"/> <param name="peer_timeout" value="$(arg peer_timeout)"/>
      <param name="controller" value="$(arg controller)"/> <param name="analytic_gain" value="$(arg analytic_gain)"/>
      <param name="odom_frame" value="robot2/odom"/>
      <rosparam param="odom_origin" subst_value="true">$(arg origin2)</rosparam>
    </node>
  </group>
  <group ns="robot3">
    <node pkg="formation_deploy" type="deploy_node" name="deploy" output="$(arg output)" required="true">
      <param name="checkpoint" value="$(arg checkpoint)"/>
      <param name="robot" value="3"/> <param name="robots" value="4"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="v_max" value="$(arg v_max)"/> <param name="omega_max" value="$(arg omega_max)"/>
      <param name="accel_max" value="$(arg accel_max)"/> <param name="alpha_max" value="$(arg alpha_max)"/>
      <param name="pose_timeout" value="$(arg pose_timeout)"/> <param name="peer_timeout" value="$(arg peer_timeout)"/>
      <param name="controller" value="$(arg controller)"/> <param name="analytic_gain" value="$(arg analytic_gain)"/>
      <param name="odom_frame" value="robot3/odom"/>
      <rosparam param="odom_origin" subst_value="true">$(arg origin3)</rosparam>
    </node>
  </group>
  <group ns="robot4">
    <node pkg="formation_deploy" type="deploy_node" name="deploy" output="$(arg output)" required="true">
      <param name="checkpoint" value="$(arg checkpoint)"/>
      <param name="robot" value="4"/> <param name="robots" value="4"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="v_max" value="$(arg v_max)"/> <param name="omega_max" value="$(arg omega_max)"/>
      <param name="accel_max" value="$(arg accel_max)"/> <param name="alpha_max" value="$(arg alpha_max)"/>
      <param name="pose_timeout" value="$(arg pose_timeout)"/> <param name="peer_timeout" value="$(arg peer_timeout)"/>
      <param name="controller" value="$(arg controller)"/> <param name="analytic_gain" value="$(arg analytic_gain)"/>
      <param name="odom_frame" value="robot4/odom"/>
      <rosparam param="odom_origin" subst_value="true">$(arg origin4)</rosparam>
    </node>
  </group>

  <node if="$(arg viz)" pkg="formation_deploy" type="formation_viz_node" name="formation_viz" output="$(arg output)">
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="frame_id" value="$(arg viz_frame)"/>
    <param name="trail_length" value="$(arg trail_length)"/>
    <rosparam param="odom_origins" subst_value="true">[$(arg origin1), $(arg origin2), $(arg origin3), $(arg origin4)]</rosparam>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/formation.rviz -f $(arg viz_frame)"/>
</launch>
