<!--
  navlab: navigate to {goal}, replanning at 1 Hz, with local recoveries for planning and
  control and a global recovery sequence (clear both costmaps, spin, wait, back up) that
  runs its steps in order (a step that cannot run, such as a spin blocked by an obstacle,
  does not end the sequence) and is abandoned as soon as a new goal arrives.
  Written for navlab in the style of Nav2's default trees (Nav2 node names and ports).
-->
<root BTCPP_format="4" main_tree_to_execute="NavigateWReplanningAndRecovery">
  <BehaviorTree ID="NavigateWReplanningAndRecovery">
    <RecoveryNode number_of_retries="6" name="NavigateRecovery">
      <PipelineSequence name="NavigateWithReplanning">
        <ControllerSelector selected_controller="{selected_controller}"
                            default_controller="FollowPath" topic_name="controller_selector"/>
        <PlannerSelector selected_planner="{selected_planner}" default_planner="GridBased"
                         topic_name="planner_selector"/>
        <RateController hz="1.0">
          <RecoveryNode number_of_retries="1" name="ComputePathToPose">
            <ComputePathToPose goal="{goal}" path="{path}" planner_id="{selected_planner}"
                               error_code_id="{compute_path_error_code}"
                               error_msg="{compute_path_error_msg}"/>
            <ClearEntireCostmap name="ClearGlobalCostmap-Context"
                                service_name="global_costmap/clear_entirely_global_costmap"/>
          </RecoveryNode>
        </RateController>
        <RecoveryNode number_of_retries="1" name="FollowPath">
          <FollowPath path="{path}" controller_id="{selected_controller}"
                      error_code_id="{follow_path_error_code}"
                      error_msg="{follow_path_error_msg}"/>
          <ClearEntireCostmap name="ClearLocalCostmap-Context"
                              service_name="local_costmap/clear_entirely_local_costmap"/>
        </RecoveryNode>
      </PipelineSequence>
      <ReactiveFallback name="RecoveryFallback">
        <GoalUpdated/>
        <SequenceWithMemory name="RecoverySteps">
          <ClearEntireCostmap name="ClearLocalCostmap-Subtree"
                              service_name="local_costmap/clear_entirely_local_costmap"/>
          <ClearEntireCostmap name="ClearGlobalCostmap-Subtree"
                              service_name="global_costmap/clear_entirely_global_costmap"/>
          <ForceSuccess><Spin spin_dist="1.57" error_code_id="{spin_error_code}"/></ForceSuccess>
          <ForceSuccess><Wait wait_duration="2.0"/></ForceSuccess>
          <ForceSuccess><BackUp backup_dist="0.30" backup_speed="0.10"
                                error_code_id="{backup_error_code}"/></ForceSuccess>
        </SequenceWithMemory>
      </ReactiveFallback>
    </RecoveryNode>
  </BehaviorTree>
</root>
