"""Pure bag helpers on rosbags: typestore with the project messages, readers to numpy, recovery. No rclpy."""
