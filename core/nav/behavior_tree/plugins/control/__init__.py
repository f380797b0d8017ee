"""nav2_behavior_tree/plugins/control: PipelineSequence, RecoveryNode, RoundRobin."""
