"""nav2_behavior_tree/plugins/action: action-server clients (BtActionNode), service calls and
the server-less goal, path and selector actions."""
