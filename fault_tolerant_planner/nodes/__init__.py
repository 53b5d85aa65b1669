"""ROS 2 nodes: thin translations between messages and the core."""
