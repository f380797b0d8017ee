<!--
  navlab teaching tree: Fallback. Try the first option (drive ahead if the path is clear);
  when it fails, try turning left; if even that is refused, wait and try again.
-->
<root BTCPP_format="4" main_tree_to_execute="FallbackDemo">
  <BehaviorTree ID="FallbackDemo">
    <Repeat num_cycles="-1">
      <Fallback name="FindAWay">
        <Sequence name="GoStraight">
          <Inverter><IsPathBlocked distance="0.7"/></Inverter>
          <DriveFor speed="0.25" duration="2.0"/>
        </Sequence>
        <Turn name="TurnLeft" angle="0.8" angular_speed="0.6"/>
        <WaitFor seconds="1.0"/>
      </Fallback>
    </Repeat>
  </BehaviorTree>
</root>
