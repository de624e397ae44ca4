"""Pictures of a run, with matplotlib (Agg): pure, no rclpy; the tools call them."""
