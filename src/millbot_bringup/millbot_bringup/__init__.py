"""millbot_bringup: bag IO (bag_types, bag_writer, bag_reader, bag_recovery; bagio), comparison (compare,
compare_metrics, compare_tables, compare_figures), recorder node, millbot CLI."""
