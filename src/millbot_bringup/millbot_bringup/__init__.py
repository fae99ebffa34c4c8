"""millbot_bringup: bag IO (bagio), comparison (compare), recorder node, millbot CLI."""
