"""millbot_common: the topic table, the vectorised CDR codecs and the typed plan_info every millbot package shares
(no rclpy)."""
