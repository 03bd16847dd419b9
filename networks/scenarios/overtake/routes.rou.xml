<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <vType id="slow" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" maxSpeed="4"/>
  <trip id="slow" type="slow" depart="0" from="WE" to="WE" departLane="0" departPos="100" departSpeed="max"/>
  <trip id="ego0" type="car" depart="0" from="WE" to="WE" departLane="0" departSpeed="max"/>
</routes>
