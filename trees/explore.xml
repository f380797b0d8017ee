<!--
  navlab: map the lab without a joystick. Explore drives to frontiers (explore_lite's
  semantics, node /explore) until none is left; then the robot waits. Runs on its own (it
  reads no goal): load it in the BT tab, or Session.load_tree_file("trees/explore.xml").
-->
<root BTCPP_format="4" main_tree_to_execute="ExploreLab">
  <BehaviorTree ID="ExploreLab">
    <Sequence name="ExploreThenRest">
      <Explore name="ExploreFrontiers"/>
      <Wait wait_duration="1.0"/>
    </Sequence>
  </BehaviorTree>
</root>
