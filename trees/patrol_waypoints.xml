<!--
  navlab: patrol forever over the poses in {patrol_waypoints}. Each round copies them into
  {goals}, then drives through them (replanning every 2 s, dropping the poses already
  passed); a failed round is recovered by clearing the costmaps and waiting.
  Written for navlab in Nav2's style.
-->
<root BTCPP_format="4" main_tree_to_execute="PatrolWaypoints">
  <BehaviorTree ID="PatrolWaypoints">
    <Repeat num_cycles="-1">
      <Sequence name="PatrolRound">
        <SetBlackboard output_key="goals" value="{patrol_waypoints}"/>
        <RecoveryNode number_of_retries="3" name="PatrolRecovery">
          <PipelineSequence name="DriveThroughWaypoints">
            <RateController hz="0.5">
              <ReactiveSequence>
                <RemovePassedGoals input_goals="{goals}" output_goals="{goals}" radius="0.5"/>
                <ComputePathThroughPoses goals="{goals}" path="{path}" planner_id="GridBased"/>
              </ReactiveSequence>
            </RateController>
            <FollowPath path="{path}" controller_id="FollowPath"/>
          </PipelineSequence>
          <Sequence name="PatrolRecoveryActions">
            <ClearEntireCostmap service_name="local_costmap/clear_entirely_local_costmap"/>
            <ClearEntireCostmap service_name="global_costmap/clear_entirely_global_costmap"/>
            <Wait wait_duration="2.0"/>
          </Sequence>
        </RecoveryNode>
      </Sequence>
    </Repeat>
  </BehaviorTree>
</root>
