<!--
  A deliberately wrong solution: plan once a second and follow the path, with no recovery.
  When the wall closes the corridor the controller fails and so does the whole tree.
-->
<root BTCPP_format="4" main_tree_to_execute="NoRecovery">
  <BehaviorTree ID="NoRecovery">
    <PipelineSequence name="NavigateWithReplanning">
      <RateController hz="1.0">
        <ComputePathToPose goal="{goal}" path="{path}" planner_id="GridBased"/>
      </RateController>
      <FollowPath path="{path}" controller_id="FollowPath"/>
    </PipelineSequence>
  </BehaviorTree>
</root>
