<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <vType id="slow" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" maxSpeed="4"/>
  <vType id="fast" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" speedFactor="1.8"/>
  <trip id="slow" type="slow" depart="0" from="WE" to="WE" departLane="0" departPos="100" departSpeed="max"/>
  <trip id="ego0" type="car" depart="0" from="WE" to="WE" departLane="0" departSpeed="max"/>
  <trip id="fast" type="fast" depart="4.5" from="WE" to="WE" departLane="1" departSpeed="25"/>
  <trip id="beside" type="car" depart="10.6" from="WE" to="WE" departLane="1" departPos="118" departSpeed="8"/>
</routes>
