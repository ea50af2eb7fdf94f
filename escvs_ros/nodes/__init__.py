"""rclpy nodes of escvs_ros (each module runs with ``python -m escvs_ros.nodes.<name>``)."""
