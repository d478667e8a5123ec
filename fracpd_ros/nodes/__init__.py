"""ROS 2 nodes: thin adapters around the core, the only modules that import rclpy."""
