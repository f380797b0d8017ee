"""Nav2's BT node plugins, laid out as nav2_behavior_tree/plugins: ``action``, ``condition``,
``decorator`` and ``control``, one module per Nav2 source file (or per family of them)."""
