"""Pure divergence detection over a sliding window of swing angles. Nothing here imports rclpy."""
