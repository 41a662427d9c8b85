"""rclpy nodes hosting the core modules on the lockstep clock (no physics here)."""
