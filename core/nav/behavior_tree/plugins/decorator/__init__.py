"""nav2_behavior_tree/plugins/decorator."""
