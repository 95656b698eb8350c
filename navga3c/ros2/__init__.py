"""ROS 2 without a ROS 2 installation: the project's topics as DDS topics (Eclipse Cyclone DDS, the DDS of
ROS 2's ``rmw_cyclonedds_cpp``), one ``ROS_DOMAIN_ID`` per simulator (docs/ros2.md). Nothing here is
imported unless ROS 2 is asked for."""
