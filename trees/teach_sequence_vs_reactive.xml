<!--
  navlab teaching tree: Sequence vs ReactiveSequence.
  ReactiveDrive (the main tree) re-checks "path clear?" on every tick, so the robot stops as
  soon as something appears ahead. PlainDrive checks once and then drives blindly for 6 s:
  load it with tree ID "PlainDrive" and compare.
-->
<root BTCPP_format="4" main_tree_to_execute="ReactiveDrive">
  <BehaviorTree ID="ReactiveDrive">
    <Repeat num_cycles="-1">
      <Fallback>
        <ReactiveSequence name="DriveWhileClear">
          <Inverter><IsPathBlocked distance="0.6"/></Inverter>
          <DriveFor speed="0.3" duration="6.0"/>
        </ReactiveSequence>
        <Turn angle="1.2" angular_speed="0.6"/>
      </Fallback>
    </Repeat>
  </BehaviorTree>
  <BehaviorTree ID="PlainDrive">
    <Repeat num_cycles="-1">
      <Fallback>
        <Sequence name="CheckOnceThenDrive">
          <Inverter><IsPathBlocked distance="0.6"/></Inverter>
          <DriveFor speed="0.3" duration="6.0"/>
        </Sequence>
        <Turn angle="1.2" angular_speed="0.6"/>
      </Fallback>
    </Repeat>
  </BehaviorTree>
</root>
