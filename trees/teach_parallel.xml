<!--
  navlab teaching tree: Parallel. Drive and watch at the same time: the watcher child keeps
  RUNNING while the path is clear and FAILS when it is blocked, which (failure_count=1)
  stops the drive at once; then the robot turns away and starts again.
-->
<root BTCPP_format="4" main_tree_to_execute="ParallelDemo">
  <BehaviorTree ID="ParallelDemo">
    <Repeat num_cycles="-1">
      <Sequence>
        <ForceSuccess>
          <Parallel success_count="1" failure_count="1" name="DriveAndWatch">
            <DriveFor speed="0.3" duration="8.0"/>
            <KeepRunningUntilFailure name="Watcher">
              <Inverter><IsPathBlocked distance="0.6"/></Inverter>
            </KeepRunningUntilFailure>
          </Parallel>
        </ForceSuccess>
        <Turn angle="1.57" angular_speed="0.7"/>
        <WaitFor seconds="0.5"/>
      </Sequence>
    </Repeat>
  </BehaviorTree>
</root>
