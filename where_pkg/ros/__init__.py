"""ROS glue: the only part of where_pkg that imports rospy and the message types."""
