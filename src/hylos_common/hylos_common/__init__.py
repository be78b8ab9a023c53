"""ROS node machinery shared by the Hylos control nodes and the sim bridge."""
