"""millbot_common: the topic table and the vectorised CDR codecs every millbot package shares (no rclpy)."""
