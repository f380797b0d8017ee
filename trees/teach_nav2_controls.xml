<!--
  navlab teaching tree: Nav2's control nodes.
  * PipelineSequence: a slow "re-plan" step (RateController at 0.5 Hz around a short wait)
    keeps RUNNING between its runs while the pipeline moves on to driving.
  * RecoveryNode: when driving fails (path blocked), run a recovery, then retry driving in
    the same tick, up to 10 times.
  * RoundRobin: each recovery attempt uses the next behaviour (turn, back up, wait, ...).
-->
<root BTCPP_format="4" main_tree_to_execute="Nav2ControlsDemo">
  <BehaviorTree ID="Nav2ControlsDemo">
    <RecoveryNode number_of_retries="10" name="DriveRecovery">
      <PipelineSequence name="PlanAndDrive">
        <RateController hz="0.5">
          <WaitFor name="Replan" seconds="0.2"/>
        </RateController>
        <Repeat num_cycles="-1">
          <ReactiveSequence name="DriveWhileClear">
            <Inverter><IsPathBlocked distance="0.6"/></Inverter>
            <DriveFor speed="0.3" duration="3.0"/>
          </ReactiveSequence>
        </Repeat>
      </PipelineSequence>
      <RoundRobin wrap_around="true" name="RecoveryActions">
        <Turn angle="1.2" angular_speed="0.6"/>
        <DriveFor name="BackUp" speed="-0.15" duration="1.5"/>
        <Turn angle="-2.0" angular_speed="0.6"/>
        <WaitFor seconds="1.0"/>
      </RoundRobin>
    </RecoveryNode>
  </BehaviorTree>
</root>
