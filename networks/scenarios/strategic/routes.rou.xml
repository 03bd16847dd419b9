<routes>
  <vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>
  <route id="left" edges="WA AB BJ JN"/>
  <vehicle id="ego0" type="car" depart="0" route="left" departLane="0" departSpeed="max"/>
</routes>
